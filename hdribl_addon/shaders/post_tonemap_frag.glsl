/* Final pass: sanitize -> + bloom -> x exposure -> x vignette -> tone curve (Jorge & Frishert
 * 2007, eq. 1 and 2); core/tonemap.py combine() is the fp64 reference. exposure = linear
 * multiplier. Output is display-referred linear: Blender's 'Standard' view transform applies
 * the sRGB encoding. */
#ifdef USE_BLOOM
vec3 bloom_level(sampler2D t, int k)
{
  vec2 uvk = gl_FragCoord.xy / (float(1 << k) * vec2(textureSize(t, 0)));
  return texture(t, uvk).rgb;
}
#endif

void main()
{
  vec3 c = sanitize(texelFetch(hdr, ivec2(gl_FragCoord.xy), 0).rgb);
#if !defined(TONEMAP_NONE)
  c = max(c, vec3(0.0));
#endif
#ifdef USE_BLOOM
  vec3 b = bloom_w0.x * bloom_level(bloom1, 1);
#  if BLOOM_LEVELS > 1
  b += bloom_w0.y * bloom_level(bloom2, 2);
#  endif
#  if BLOOM_LEVELS > 2
  b += bloom_w0.z * bloom_level(bloom3, 3);
#  endif
#  if BLOOM_LEVELS > 3
  b += bloom_w0.w * bloom_level(bloom4, 4);
#  endif
#  if BLOOM_LEVELS > 4
  b += bloom_w1.x * bloom_level(bloom5, 5);
#  endif
#  if BLOOM_LEVELS > 5
  b += bloom_w1.y * bloom_level(bloom6, 6);
#  endif
  c += b;
#endif
  c *= exposure;
#ifdef USE_VIGNETTE
  /* vignette = (strength, radius, softness, aspect); r = 1 at a corner */
  vec2 size = vec2(textureSize(hdr, 0));
  vec2 q = (gl_FragCoord.xy / size * 2.0 - 1.0) * vec2(vignette.w, 1.0);
  float r = length(q) / length(vec2(vignette.w, 1.0));
  float t = clamp((r - vignette.y) / max(vignette.z, 1e-6), 0.0, 1.0);
  c *= 1.0 - vignette.x * t * t * (3.0 - 2.0 * t);
#endif
#if defined(TONEMAP_REINHARD_RGB)
  c = c / (c + 1.0); /* eq. (2) */
#elif defined(TONEMAP_REINHARD_LUMINANCE)
  float l = luminance(c);
  c *= l > 0.0 ? 1.0 / (l + 1.0) : 0.0; /* eq. (1): c * (L / (L + 1)) / L */
#endif
  out_color = vec4(c, 1.0);
}
