/* Principled layers over GLOSSY's base (issue 27): sheen, coat, specular tint. fp64 statement:
 * core/layers.py (layered); Cycles' layering: svm_closure.h (each layer scales those below by
 * one minus the largest channel of its albedo).
 *
 * Every mesh variant includes this file; without PRINCIPLED_LAYERS (gpu/materials.py
 * layer_defines) its hooks are the identity, so other materials compile what they did:
 *   LAYERS_OVER(x)      brdf.glsl GLOSSY's radiance x under the layers (top + w x)
 *   LAYERS_BELOW(x)     mesh_frag.glsl: emission and the direct lights, scaled by w
 *   DIELECTRIC_F0(fd)   the dielectric F0 (x specular tint)
 *   SPEC_BELOW(spec_d)  the base's weight under the dielectric layer
 * The layer parameters: MaterialBlock rows layer[0..3] (core/layers.py PrincipledLayers.rows). */

#ifdef PRINCIPLED_LAYERS
#define LAYER_COAT_WEIGHT mblock.layer[0].x
#define LAYER_COAT_ROUGHNESS mblock.layer[0].y
#define LAYER_COAT_IOR mblock.layer[0].z
#define LAYER_SHEEN_WEIGHT mblock.layer[0].w
#define LAYER_COAT_TINT mblock.layer[1].rgb
#define LAYER_SHEEN_ROUGHNESS mblock.layer[1].w
#define LAYER_SHEEN_TINT mblock.layer[2].rgb
#define LAYER_SPECULAR_TINT mblock.layer[3].rgb

vec3 layers_top = vec3(0.0);   /* the sheen's and the coat's radiance */
vec3 layer_weight = vec3(1.0); /* what they leave for the base, its emission and the lights */

float max3(vec3 c)
{
  return max(c.r, max(c.g, c.b));
}

#ifdef LAYER_SHEEN
/* (E, k1, k2) at (n.v, roughness): the microfiber sheen's albedo (Cycles' fit) and its LTC's zonal
 * moments, SHEEN_SIZE^2 nodes at i / (SHEEN_SIZE - 1) (core/layers.py sheen_table, generated as
 * SHEEN_T by gpu/materials.py), bilinear with the inputs clamped as Cycles' lookup_table_read_2D
 * (core/layers.py sheen_lookup). */
vec3 sheen_t(float nv, float roughness)
{
  vec2 xy = vec2(clamp(nv, 0.0, 1.0), clamp(roughness, 1e-3, 1.0)) * float(SHEEN_SIZE - 1);
  ivec2 p = min(ivec2(floor(xy)), ivec2(SHEEN_SIZE - 2));
  vec2 w = xy - vec2(p);
  int i = p.y * SHEEN_SIZE + p.x;
  vec3 a = mix(SHEEN_T[i], SHEEN_T[i + 1], w.x);
  vec3 b = mix(SHEEN_T[i + SHEEN_SIZE], SHEEN_T[i + SHEEN_SIZE + 1], w.x);
  return mix(a, b, w.y);
}

/* the lobe's radiance per unit albedo, g0 + k1 g1(n) + k2 g2(n), the bands from the irradiance
 * along n, -n and the six axes (core/layers.py sheen_radiance) */
vec3 sheen_radiance(vec3 n, float k1, float k2)
{
  vec3 ep = probe_irradiance(n) * (1.0 / M_PI);
  vec3 em = probe_irradiance(-n) * (1.0 / M_PI);
  vec3 g0 = (probe_irradiance(vec3(1.0, 0.0, 0.0)) + probe_irradiance(vec3(-1.0, 0.0, 0.0)) +
             probe_irradiance(vec3(0.0, 1.0, 0.0)) + probe_irradiance(vec3(0.0, -1.0, 0.0)) +
             probe_irradiance(vec3(0.0, 0.0, 1.0)) + probe_irradiance(vec3(0.0, 0.0, -1.0))) * (1.0 / (6.0 * M_PI));
  vec3 l = g0 + k1 * 0.75 * (ep - em) + k2 * (2.0 * (ep + em) - 4.0 * g0);
#ifdef USE_AO
  l *= ao_visibility; /* the ring of a lobe occluded as the irradiance is */
#endif
  return max(l, vec3(0.0));
}
#endif

/* The layers above the base at this fragment: sets layers_top and layer_weight (core/layers.py
 * layered). v: eye -> surface, n: the shading normal on the eye's side (the coat's too: Coat
 * Normal unlinked is the Normal input in Cycles). */
void principled_layers(vec3 v, vec3 n, float cos_i)
{
  layers_top = vec3(0.0);
  layer_weight = vec3(1.0);
#ifdef LAYER_SHEEN
  /* sheen s t E times its broad ring of a lobe over the probe's low frequencies */
  vec3 sh = sheen_t(cos_i, LAYER_SHEEN_ROUGHNESS);
  vec3 e = max(LAYER_SHEEN_WEIGHT, 0.0) * max(LAYER_SHEEN_TINT, vec3(0.0)) * sh.x;
  layers_top += e * sheen_radiance(n, sh.y, sh.z);
  layer_weight *= clamp(1.0 - max3(e), 0.0, 1.0);
#endif
#ifdef LAYER_COAT
  /* a dielectric GGX layer of F0 ((ior - 1) / (ior + 1))^2 (the split sum's albedo), then the
   * tint as Beer's law through a unit-thickness coat along the refracted view ray */
  float c = max(LAYER_COAT_WEIGHT, 0.0);
  float rc = clamp(LAYER_COAT_ROUGHNESS, 0.0, 1.0);
#ifdef GRAPH_COAT_NORMAL
  /* the Coat Normal input's own graph (a normal map), on the eye's side as n is */
  vec3 nc = dot(g_coat_normal, n) < 0.0 ? -g_coat_normal : g_coat_normal;
  float cos_c = clamp(-dot(nc, v), 0.0, 1.0);
#else
  vec3 nc = n;
  float cos_c = cos_i;
#endif
  float ior = max(LAYER_COAT_IOR, 1.0);
  float f0 = (ior - 1.0) / (ior + 1.0);
  vec3 ec = ggx_albedo(vec3(f0 * f0), ggx_dfg(cos_c, rc));
  layers_top += layer_weight * c * ec * (ggx_prefiltered(reflect(v, nc), rc) * ao_specular(cos_c, rc));
  layer_weight *= clamp(1.0 - c * ec, 0.0, 1.0);
  float cos_t = sqrt(max(1.0 - (1.0 - cos_c * cos_c) / (ior * ior), 1e-8));
  layer_weight *= mix(vec3(1.0), pow(max(LAYER_COAT_TINT, vec3(0.0)), vec3(1.0 / cos_t)), c);
#endif
}

#define LAYERS_OVER(x) (layers_top + layer_weight * (x))
#define LAYERS_BELOW(x) (layer_weight * (x))
#else
#define LAYERS_OVER(x) (x)
#define LAYERS_BELOW(x) (x)
#endif

#ifdef LAYER_SPEC_TINT
/* Cycles' generalized Schlick: f0 = F0(ior) 2 level x Specular Tint, f90 = 1 */
#define DIELECTRIC_F0(fd) (vec3(fd) * max(LAYER_SPECULAR_TINT, vec3(0.0)))
#define SPEC_BELOW(spec_d) vec3(1.0 - max3(spec_d))
#else
#define DIELECTRIC_F0(fd) vec3(fd)
#define SPEC_BELOW(spec_d) (1.0 - (spec_d))
#endif
