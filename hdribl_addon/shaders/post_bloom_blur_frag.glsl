/* One direction of the separable binomial blur: weights C(n, i) / 2^n, n = TAPS - 1 (Pascal's
 * triangle, computed exactly in float), edge-clamped. axis 0 = x, 1 = y.
 * Reference: core/bloom.py blur_1d / binomial_weights. */
void main()
{
  ivec2 size = textureSize(src, 0);
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 d = axis == 0 ? ivec2(1, 0) : ivec2(0, 1);
  const int n = TAPS - 1;
  float c = 1.0;
  float norm = exp2(float(n));
  vec3 sum = vec3(0.0);
  for (int i = 0; i <= n; i++) {
    ivec2 q = clamp(p + d * (i - n / 2), ivec2(0), size - 1);
    sum += (c / norm) * texelFetch(src, q, 0).rgb;
    c = c * float(n - i) / float(i + 1);
  }
  out_color = vec4(sum, 1.0);
}
