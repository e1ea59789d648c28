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

vec3 probe_fetch(ivec2 t)
{
  return probe_decode(texelFetch(env, t, 0));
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
  ivec2 t00, t10, t01, t11;
  vec2 w;
  cube_bilinear(d, textureSize(env, 0).x, t00, t10, t01, t11, w);
  return mix(mix(probe_fetch(t00), probe_fetch(t10), w.x), mix(probe_fetch(t01), probe_fetch(t11), w.x), w.y);
}
#endif
