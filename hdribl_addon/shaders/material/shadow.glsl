/* Directional lights with soft shadow maps: the probe's extracted lights and Blender's Sun
 * lamps (core/shadows.py is the fp64 statement, its module notes the derivation; gpu/shadows.py
 * builds the LightBlock and the shadow atlas). Compiled into the receiving BRDFs' variants
 * (DIFFUSE, PORCELAIN, GLOSSY: gpu/materials.py mesh_spec, DIRECT_LIGHTS) after brdf.glsl;
 * mesh_frag.glsl adds direct_lights() to the shaded radiance in one place.
 *
 * lblock.light[i] (LIGHT_COUNT of them, the first SHADOW_COUNT with a tile of the atlas):
 *   to_shadow  world -> shadow clip (core/shadows.py shadow_frame)
 *   right.xyz, up.xyz  the map's axes; right.w = texel size (world), up.w = depth range z1 - z0
 *   dir_tan    xyz = unit direction towards the light, w = tan(angle / 2)
 *   color      rgb = irradiance at normal incidence, w = tile index (-1: no shadow)
 *   params     x = z0, y = sin^2(angle / 2), z = cot(angle / 2)
 * lblock.shadow = (tile size in texels, bias in texels, 0, 0). */

#define SHADOW_GRADIENT_MAX 4.0  /* core/shadows.py GRADIENT_MAX */
#define SHADOW_SEARCH_MAX 24.0   /* core/shadows.py SEARCH_TEXELS_MAX */

/* Irradiance of a uniform disc relative to normal incidence (core/probe_lights.py
 * disc_irradiance: Snyder 1996; Lagarde & de Rousiers 2014, the horizon-cut disc). */
float disc_irradiance(float c, float sin2, float cot_a)
{
  c = clamp(c, -1.0, 1.0);
  if (c * c >= sin2) {
    return max(c, 0.0);
  }
  float sb = sqrt(max(1.0 - c * c, 1e-12));
  float y = clamp(-cot_a * c / sb, -1.0, 1.0);
  float q = sb * sqrt(1.0 - y * y);
  float e = (c * acos(y) - cot_a * q) * sin2 + atan(q, cot_a);
  return clamp(e / (M_PI * sin2), 0.0, 1.0);
}

#if SHADOW_COUNT > 0
/* Interleaved gradient noise (Jimenez, "Next Generation Post Processing in Call of Duty:
 * Advanced Warfare", SIGGRAPH 2014): the taps' rotation per pixel. */
float shadow_noise()
{
  return fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715))));
}

/* Vogel's golden-angle spiral on the unit disc (core/shadows.py vogel_disc). */
vec2 vogel_disc(int k, float rotation)
{
  float r = sqrt((float(k) + 0.5) / float(SHADOW_SAMPLES));
  float a = float(k) * 2.399963229728653 + rotation;
  return r * vec2(cos(a), sin(a));
}

/* The 2 x 2 map depths around atlas position p (texels) and their texel centres relative to p0
 * (the receiver): textureGather's order (0, 1), (1, 1), (1, 0), (0, 0). inv_size: 1 / the
 * atlas's size. */
vec4 shadow_gather(vec2 p, vec2 p0, vec2 inv_size, out vec2 c00)
{
  vec2 q0 = floor(p - 0.5);
  c00 = q0 + 0.5 - p0;
  return textureGather(shadow_map, (q0 + 1.0) * inv_size);
}

/* The test depths of those four texels on the receiver's plane (d_r at p0, slope gt per
 * texel; corner = (gt.y, gt.x + gt.y, gt.x, 0), the other three texels' steps from (0, 0)). */
vec4 shadow_refs(float dr, vec2 c00, vec2 gt, vec4 corner)
{
  return vec4(dr + dot(c00, gt)) + corner;
}

/* Percentage-closer soft shadow of light i at world position p with the geometric normal ng
 * (on the eye's side): 1 lit, 0 in the umbra (core/shadows.py pcss_visibility). */
float shadow_visibility(int i, vec3 p, vec3 ng)
{
  vec3 l = lblock.light[i].dir_tan.xyz;
  float t = lblock.light[i].right.w;
  float range = lblock.light[i].up.w;
  float size = lblock.shadow.x;
  float bias = lblock.shadow.y;
  float cos_t = clamp(dot(ng, l), -1.0, 1.0);
  float sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
  /* normal offset (Holbert 2011), then the constant bias towards the light */
  vec3 s = (lblock.light[i].to_shadow * vec4(p + ng * (bias * t * sin_t), 1.0)).xyz;
  float tile = lblock.light[i].color.w * size;
  vec2 p0 = (s.xy * 0.5 + 0.5) * size + vec2(tile, 0.0);
  float dr = s.z * 0.5 + 0.5 - bias * t / range;
  /* receiver-plane depth slope (Isidoro 2006): n.f = -n.l */
  float nf = -cos_t;
  nf = abs(nf) < 1e-6 ? -1e-6 : nf;
  vec2 g = -vec2(dot(ng, lblock.light[i].right.xyz), dot(ng, lblock.light[i].up.xyz)) / nf;
  g *= min(1.0, SHADOW_GRADIENT_MAX / max(length(g), 1e-30));
  vec2 gt = g * (t / range); /* map depth per texel */
  vec2 lo = vec2(tile + 1.0, 1.0);
  vec2 hi = vec2(tile + size - 1.0, size - 1.0); /* taps stay inside the light's tile */
  float rot = 6.28318530718 * shadow_noise();
  vec2 c00;
  vec2 inv_size = 1.0 / vec2(textureSize(shadow_map, 0));
  vec4 corner = vec4(gt.y, gt.x + gt.y, gt.x, 0.0);
  /* The coarse test: the receiver's own 2 x 2 texels and (soft shadows) four more at 0.75 of
   * the search radius. No blocker among them: lit; all blocked and a filter that fits inside
   * them: the umbra (hard shadows: the receiver's 2 x 2 alone, the filter's one texel). Only the other pixels (the penumbrae) run the
   * full search and filter: their loops run zero times elsewhere, and llvmpipe leaves a loop
   * once every lane of a block has (a branch would run both sides, docs/platform.md). */
#ifdef SHADOW_SOFT
  float tan_h = lblock.light[i].dir_tan.w;
  /* the widest penumbra a receiver at this depth can have */
  float rs = clamp(dr * range * tan_h / t, 1.5, SHADOW_SEARCH_MAX);
#define SHADOW_COARSE 5
#else
  float rs = 1.0;
#define SHADOW_COARSE 1
#endif
  float sum = 0.0;
  float cnt = 0.0;
  for (int k = 0; k < SHADOW_COARSE; k++) {
    vec2 o = k == 0 ? vec2(0.0) : 0.75 * rs * vec2(k < 3 ? 1.0 : -1.0, (k & 1) == 1 ? 1.0 : -1.0);
    vec4 d = shadow_gather(clamp(p0 + o, lo, hi), p0, inv_size, c00);
    vec4 blk = vec4(lessThan(d, shadow_refs(dr, c00, gt, corner)));
    sum += dot(blk, d);
    cnt += dot(blk, vec4(1.0));
  }
#ifdef SHADOW_SOFT
  /* Fernando 2005: w = (d_r - d_b) tan(angle / 2) 2, filtered over a disc of radius w / 2 */
  float rf = max((dr - sum / max(cnt, 1.0)) * range * tan_h / t, 1.0);
  bool decided = cnt == 0.0 || (cnt == 20.0 && rf <= 0.75 * rs);
#else
  float rf = 1.0;
  bool decided = cnt == 0.0 || cnt == 4.0;
#endif
  float coarse = cnt == 0.0 ? 1.0 : 0.0;
  int n = decided ? 0 : SHADOW_SAMPLES;
#ifdef SHADOW_SOFT
  /* blocker search over the search disc */
  for (int k = 0; k < n; k++) {
    vec2 q = clamp(p0 + rs * vogel_disc(k, rot), lo, hi);
    vec4 d = shadow_gather(q, p0, inv_size, c00);
    vec4 blk = vec4(lessThan(d, shadow_refs(dr, c00, gt, corner)));
    sum += dot(blk, d);
    cnt += dot(blk, vec4(1.0));
  }
  rf = max((dr - sum / max(cnt, 1.0)) * range * tan_h / t, 1.0);
#endif
  float lit = 0.0;
  for (int k = 0; k < n; k++) {
    vec2 q = clamp(p0 + rf * vogel_disc(k, rot), lo, hi);
    vec4 d = shadow_gather(q, p0, inv_size, c00);
    lit += dot(vec4(greaterThanEqual(d, shadow_refs(dr, c00, gt, corner))), vec4(1.0));
  }
  return decided ? coarse : lit / (4.0 * float(SHADOW_SAMPLES));
}
#endif

/* What light i delivers through the material's BRDF for unit irradiance at normal incidence,
 * unshadowed (core/shadows.py diffuse_direct, ggx_direct): v eye -> surface, n the shading
 * normal on the eye's side. MIRROR and GLASS are not compiled with lights (they read the
 * original probe, sun included). */
vec3 direct_response(vec3 v, vec3 n, int i, vec3 albedo)
{
  vec3 l = lblock.light[i].dir_tan.xyz;
  float e = disc_irradiance(dot(n, l), lblock.light[i].params.y, lblock.light[i].params.z);
  float cos_i = clamp(-dot(n, v), 0.0, 1.0);
#if defined(BRDF_DIFFUSE)
  return albedo * (e * (1.0 / M_PI));
#elif defined(BRDF_PORCELAIN)
  /* the diffuse base under the coat, weighted as shade() weights the probe's (1 - F) */
  return (1.0 - fresnel_term(cos_i, 1.0, MAT_IOR)) * albedo * (e * (1.0 / M_PI));
#elif defined(BRDF_GLOSSY)
  float rough = clamp(SURFACE_ROUGHNESS, 0.0, 1.0);
  float metal = clamp(SURFACE_METALLIC, 0.0, 1.0);
  float fd = (MAT_IOR - 1.0) / (MAT_IOR + 1.0);
  fd = fd * fd * 2.0 * MAT_SPECULAR;
  vec2 ab = ggx_dfg(cos_i, rough);
  vec3 spec_d = ggx_albedo(DIELECTRIC_F0(fd), ab); /* x Specular Tint (layers.glsl) */
  vec3 base = (1.0 - metal) * SPEC_BELOW(spec_d) * albedo * (e * (1.0 / M_PI));
  /* analytic GGX of the light (core/shadows.py ggx_direct), the lobe widened by the disc */
  vec3 wo = -v;
  vec3 h = normalize(wo + l);
  float nv = clamp(dot(n, wo), 1e-4, 1.0);
  float nl = dot(n, l);
  float nh = clamp(dot(n, h), 0.0, 1.0);
  float vh = clamp(dot(wo, h), 0.0, 1.0);
  float a = min(1.0, rough * rough + 0.5 * lblock.light[i].dir_tan.w);
  float a2 = a * a;
  float dd = nh * nh * (a2 - 1.0) + 1.0;
  float D = a2 / (M_PI * dd * dd);
  float nl_c = clamp(nl, 1e-4, 1.0);
  float lv = 0.5 * (-1.0 + sqrt(1.0 + a2 * (1.0 - nv * nv) / (nv * nv)));
  float ll = 0.5 * (-1.0 + sqrt(1.0 + a2 * (1.0 - nl_c * nl_c) / (nl_c * nl_c)));
  float G2 = 1.0 / (1.0 + lv + ll);
  float m = 1.0 - vh;
  float m5 = m * m * m * m * m;
  vec3 f0 = mix(DIELECTRIC_F0(fd), albedo, metal);
  vec3 F = f0 + (1.0 - f0) * m5;
  /* multiple scattering as the probe's layer has it (ggx_albedo; Turquin 2019 applies the same
   * 1 + F0 (1 - E) / E to a light's single-scattering lobe) */
  float E = max(ab.x + ab.y, 1e-4);
  vec3 spec = nl > 0.0 ? F * (D * G2 / (4.0 * nv)) * (1.0 + f0 * (1.0 - E) / E) : vec3(0.0);
  return base + spec;
#else
  return vec3(0.0);
#endif
}

/* Σ_i color_i · response_i · visibility_i; ng: the geometric normal on the eye's side. The
 * shadowed lights come first (SHADOW_COUNT), so no pixel runs a shadow lookup it discards
 * (llvmpipe runs both sides of a branch, docs/platform.md). */
vec3 direct_lights(vec3 v, vec3 n, vec3 ng, vec3 albedo)
{
  vec3 sum = vec3(0.0);
#if SHADOW_COUNT > 0
  for (int i = 0; i < SHADOW_COUNT; i++) {
    sum += lblock.light[i].color.rgb * direct_response(v, n, i, albedo) * shadow_visibility(i, world_pos, ng);
  }
#endif
  for (int i = SHADOW_COUNT; i < LIGHT_COUNT; i++) {
    sum += lblock.light[i].color.rgb * direct_response(v, n, i, albedo);
  }
  return sum;
}

#ifdef SHADOW_CATCHER
/* The lights as direct_lights() without their shadows: what a shadow catcher would receive if
 * nothing stood in the way (mesh_frag.glsl). */
vec3 direct_lights_unshadowed(vec3 v, vec3 n, vec3 albedo)
{
  vec3 sum = vec3(0.0);
  for (int i = 0; i < LIGHT_COUNT; i++) {
    sum += lblock.light[i].color.rgb * direct_response(v, n, i, albedo);
  }
  return sum;
}
#endif
