/* Fragment ping-pong reduction: each output texel folds a FACTOR x FACTOR block of the level
 * above (REDUCE_FIRST: HDR pixels, else partials) until one texel is left. */
void main()
{
  ivec2 o = ivec2(gl_FragCoord.xy) * FACTOR;
  ivec2 size = textureSize(src, 0);
  vec4 acc = stats_identity();
  for (int j = 0; j < FACTOR; j++) {
    for (int i = 0; i < FACTOR; i++) {
      ivec2 p = o + ivec2(i, j);
      if (p.x < size.x && p.y < size.y) {
#ifdef REDUCE_FIRST
        acc = stats_combine(acc, stats_pixel(texelFetch(src, p, 0)));
#else
        acc = stats_combine(acc, texelFetch(src, p, 0));
#endif
      }
    }
  }
  out_color = acc;
}
