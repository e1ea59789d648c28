/* The probe cube: a 6-face atlas (env, n x 6n) read with texelFetch and filtered by hand.
 *
 * probe_radiance(d): radiance arriving from world direction d. Bilinear filtering in fp32 on
 * *decoded* texels, seamless across faces: each of the four texels around the sample point is
 * found by its own direction, so a texel centre past a face edge is re-projected onto the
 * neighbouring face (core/cubemap.py sample_cube is the fp64 reference). Hand filtering is
 * required for RGBE (filtering encoded texels is wrong) and also used for float storage:
 * llvmpipe's hardware filter quantises its weights to 8 bits (GPU vs fp64 median error
 * 3.3e-3 on a detailed probe, against ~1e-6 by hand).
 *
 * probe_encode / probe_decode: the storage format, from rgbe.glsl (PROBE_RGBE8, PROBE_RGBE16,
 * PROBE_FP16 or float). Sources: cube_common.glsl, rgbe.glsl, then this file.
 *
 * PROBE_RGBE_NAIVE_FILTER (with an RGBE storage; tests and the benchmark only, never the
 * engine): the wrong way, to show why the default exists. The hardware bilinear filter blends
 * the *encoded* texels of the face (no seams: sample points near a face edge also blend the
 * neighbouring face's texels in the atlas, so stay inside a face) and the blend is decoded,
 * with its fractional exponent kept (core/rgbe.py filter_encoded_naive). */

vec3 probe_fetch_face(int face, ivec2 p, int n)
{
  return probe_decode(texelFetch(env, cube_atlas_texel(face, p, n), 0));
}

#if defined(PROBE_RGBE_NAIVE_FILTER) && defined(PROBE_RGBE)
vec3 probe_radiance(vec3 d)
{
  int face;
  vec2 st = cube_face_st(d, face);
  /* atlas coordinate: face f covers v in [f / 6, (f + 1) / 6] */
  vec4 q = textureLod(env, vec2(st.x, (st.y + float(face)) / 6.0), 0.0) * RGBE_UNORM;
  if (q.a < 0.5) {
    return vec3(0.0);
  }
  return (q.rgb + 0.5) * exp2(q.a - 128.0 - float(RGBE_BITS));
}
#else
vec3 probe_radiance(vec3 d)
{
  int n = textureSize(env, 0).x;
  int face;
  vec2 st = cube_face_st(d, face);
  vec2 xy = st * float(n) - 0.5;
  vec2 f = floor(xy);
  vec2 w = xy - f;
  ivec2 p = ivec2(f);
  vec3 a = probe_fetch_face(face, p, n);
  vec3 b = probe_fetch_face(face, p + ivec2(1, 0), n);
  vec3 c = probe_fetch_face(face, p + ivec2(0, 1), n);
  vec3 e = probe_fetch_face(face, p + ivec2(1, 1), n);
  return mix(mix(a, b, w.x), mix(c, e, w.x), w.y);
}
#endif
