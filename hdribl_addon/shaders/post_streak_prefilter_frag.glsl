/* Light streaks, source level (1/4 resolution): the bright-pass against T = threshold * Lw
 * averaged over a 4x4 block, edge-clamped. A plain mean (no Karis weights): a single bright
 * pixel is exactly what should streak, and the mean keeps the energy the streaks report.
 * Reference: core/streaks.py prefilter. */
void main()
{
  ivec2 size = textureSize(hdr, 0);
  ivec2 o = ivec2(gl_FragCoord.xy) * 4;
  vec3 sum = vec3(0.0);
  for (int j = 0; j < 4; j++) {
    for (int i = 0; i < 4; i++) {
      sum += bright_pass(texelFetch(hdr, min(o + ivec2(i, j), size - 1), 0).rgb, threshold, knee);
    }
  }
  out_color = vec4(sum * (1.0 / 16.0), 1.0);
}
