/* BRDFs of the report (Jorge & Frishert 2007, section 2.2): mirror, glass, diffuse, porcelain;
 * and GLOSSY (GGX split sum, beyond the report).
 * One is compiled per shader variant via the BRDF_* define (gpu/materials.py mesh_spec).
 * fp64 reference of every function here: core/brdf.py and core/fresnel.py.
 *
 * Inputs: albedo = material colour (color.rgb, or its texture: mesh_frag.glsl);
 * MAT_IOR, MAT_EXACT_FRESNEL, ...: the material's named parameters (material_params.glsl).
 * shade(v, n, inside, albedo): v = unit eye -> surface direction, n = unit shading normal on the eye's
 * side, inside = the eye sees the surface from inside the mesh (a back face of a closed
 * mesh: light goes from the medium, n1 = ior, out to air, n2 = 1).
 * probe_radiance(d) (probe_sample.glsl) is the radiance arriving from direction d;
 * probe_irradiance(n) (probe_irradiance.glsl, DIFFUSE / PORCELAIN variants only) is
 * E(n) = integral of L(w) max(0, n.w) dw.
 * Ambient occlusion (issue 26; ao.glsl, before this file): every probe_irradiance(n) goes
 * through ao_irradiance(n, albedo) and every probe reflection is multiplied by
 * ao_specular(n.v, roughness) inside its own product (so a factor of exactly 1 leaves every
 * value as it is); both are the identity without AO. */

/* Screen-space reflections and refraction (issue 28; ssr.glsl, before this file in an SSR
 * variant): SCREEN_REFLECT(v, n, roughness, probe value) wraps each probe reflection (with its AO
 * factor: a ray that hits the screen sees the occluder itself), SCREEN_REFRACT(x, d, roughness,
 * probe value) glass's transmitted lookups; without SSR both are the probe value, so the code is
 * the same as before, token for token. */
#ifndef SCREEN_REFLECT
#define SCREEN_REFLECT(v, n, rough, fallback) (fallback)
#endif
#ifndef SCREEN_REFRACT
#define SCREEN_REFRACT(x, d, rough, fallback) (fallback)
#endif

#if defined(BRDF_GLASS) || defined(BRDF_PORCELAIN)
/* Schlick, "An Inexpensive BRDF Model for Physically-based Rendering", CGF 13(3) 1994,
 * eq. 24: F = F0 + (1 - F0)(1 - c)^5, F0 = ((n1 - n2) / (n1 + n2))^2. Inside the denser
 * medium (n1 > n2) c = cos(theta_t), the transmitted angle, and total internal reflection
 * ((n1/n2)^2 (1 - cos^2 theta_i) > 1) gives F = 1 (core/fresnel.py schlick). */
float fresnel_schlick(float cos_i, float n1, float n2)
{
  float f0 = (n1 - n2) / (n1 + n2);
  f0 *= f0;
  float sin2_t = (n1 / n2) * (n1 / n2) * max(0.0, 1.0 - cos_i * cos_i);
  if (sin2_t > 1.0) {
    return 1.0;
  }
  float c = (n1 > n2) ? sqrt(max(0.0, 1.0 - sin2_t)) : cos_i;
  float m = 1.0 - c;
  float m2 = m * m;
  return f0 + (1.0 - f0) * m2 * m2 * m;
}

/* Exact unpolarised reflectance of a smooth dielectric (Hecht, Optics, 4th ed., eqs.
 * 4.42-4.43; PBRT 3rd ed. sec. 8.2.1 FrDielectric): R = (r_par^2 + r_perp^2) / 2
 * (core/fresnel.py dielectric_exact). */
float fresnel_exact(float cos_i, float n1, float n2)
{
  if (n1 == n2) {
    return 0.0; /* no interface */
  }
  float sin2_t = (n1 / n2) * (n1 / n2) * max(0.0, 1.0 - cos_i * cos_i);
  if (sin2_t >= 1.0) {
    return 1.0;
  }
  float cos_t = sqrt(1.0 - sin2_t);
  float r_par = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
  float r_perp = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
  return 0.5 * (r_par * r_par + r_perp * r_perp);
}

float fresnel_term(float cos_i, float n1, float n2)
{
  return (MAT_EXACT_FRESNEL > 0.5) ? fresnel_exact(cos_i, n1, n2) : fresnel_schlick(cos_i, n1, n2);
}
#endif /* the Fresnel BRDFs: only their variants declare dielectric (gpu/materials.py mesh_spec) */

#ifdef BRDF_GLASS
/* What glass sees along d: the radiance cube, or for rough glass (GLASS_ROUGH) the
 * GGX-prefiltered radiance (ggx.glsl) at the roughness of the reflection (MAT_GLASS_ROUGHNESS) or of
 * the transmission (MAT_TRANSMISSION_ROUGHNESS, narrower: core/glass.py transmission_roughness). */
vec3 glass_radiance(vec3 d, bool transmitted)
{
#ifdef GLASS_ROUGH
  return ggx_prefiltered(d, transmitted ? MAT_TRANSMISSION_ROUGHNESS : MAT_GLASS_ROUGHNESS);
#else
  return probe_radiance(d);
#endif
}
#endif

#ifdef GLASS_TWO_INTERFACE
vec3 glass_two_interface(vec3 v, vec3 n, bool inside, vec3 albedo); /* glass_two.glsl, after this file */
#endif
#ifdef GLASS_THIN
vec3 glass_thin(vec3 v, vec3 n, vec3 albedo); /* glass_thin.glsl, after this file */
#endif

/* the GLOSSY layer's roughness and metallic: the material's, unless a texture gives them
 * (surface_inputs.glsl defines these first then) */
#ifndef SURFACE_ROUGHNESS
#define SURFACE_ROUGHNESS MAT_ROUGHNESS
#endif
#ifndef SURFACE_METALLIC
#define SURFACE_METALLIC MAT_METALLIC
#endif

vec3 shade(vec3 v, vec3 n, bool inside, vec3 albedo)
{
  float cos_i = clamp(-dot(n, v), 0.0, 1.0);
#if defined(BRDF_MIRROR)
  /* Perfect mirror: the probe in the reflection direction r = v - 2 (n.v) n, tinted. */
  return albedo * SCREEN_REFLECT(v, n, 0.0, probe_radiance(reflect(v, n)) * ao_specular(cos_i, 0.0)); /* AO: ao.glsl */
#elif defined(BRDF_GLASS)
  /* Report sec. 2.2: refraction and reflection both looked up in the probe and mixed by
   * Fresnel's term, L = F L(r) + (1 - F) color L(t). Single interface: t = refract(v, n,
   * n1/n2) indexes the probe directly. Seen from inside, n1 = ior and n2 = 1; under total
   * internal reflection GLSL's refract() returns 0 and F = 1 (core/brdf.py glass). */
#if defined(GLASS_THIN)
  /* an open surface: a thin-walled pane, both sides alike (glass_thin.glsl) */
  return glass_thin(v, n, albedo);
#elif defined(GLASS_TWO_INTERFACE)
  /* in through this surface, out through a back face; seen from inside, this single
   * interface with the same lookups (a shader runs both sides of a branch: glass_two.glsl) */
  return glass_two_interface(v, n, inside, albedo);
#else
  float ior = MAT_IOR;
  float n1 = inside ? ior : 1.0;
  float n2 = inside ? 1.0 : ior;
  float eta = n1 / n2;
  float k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
  vec3 lr = SCREEN_REFLECT(v, n, MAT_GLASS_ROUGHNESS, glass_radiance(reflect(v, n), false)); /* ssr.glsl */
  if (k < 0.0) {
    return lr; /* total internal reflection: F = 1 */
  }
  float f = fresnel_term(cos_i, n1, n2);
  vec3 t = refract(v, n, eta);
  return f * lr + (1.0 - f) * albedo * SCREEN_REFRACT(world_pos, t, MAT_TRANSMISSION_ROUGHNESS, glass_radiance(t, true));
#endif
#elif defined(BRDF_GLOSSY)
  /* Split-sum GGX (Karis 2013; ggx.glsl, core/ggx.py): a specular layer of roughness
   * MAT_ROUGHNESS over a Lambert base, blended to a metal (F0 = albedo, no base) by
   * MAT_METALLIC. Dielectric F0 = ((ior - 1) / (ior + 1))^2 * 2 * specular (MAT_IOR,
   * MAT_SPECULAR = Principled's Specular IOR Level, 0.5 = F0 of the IOR). The base is weighted
   * by 1 - the dielectric layer's albedo, so no more energy leaves than arrives (Cycles'
   * Principled layers the same way). core/ggx.py glossy is the fp64 statement. */
  float rough = clamp(SURFACE_ROUGHNESS, 0.0, 1.0); /* MAT_ROUGHNESS, or its texture */
  float metal = clamp(SURFACE_METALLIC, 0.0, 1.0);  /* MAT_METALLIC, or its texture */
#ifdef PRINCIPLED_LAYERS
  principled_layers(v, n, cos_i); /* sheen and coat above the base (layers.glsl) */
#endif
  float fd = (MAT_IOR - 1.0) / (MAT_IOR + 1.0);
  fd = fd * fd * 2.0 * MAT_SPECULAR;
  vec2 ab = ggx_dfg(cos_i, rough);
  vec3 spec_d = ggx_albedo(DIELECTRIC_F0(fd), ab); /* x Specular Tint (layers.glsl) */
  vec3 spec = mix(spec_d, ggx_albedo(albedo, ab), metal);
  vec3 base = (1.0 - metal) * SPEC_BELOW(spec_d) * albedo * ao_irradiance(n, albedo) * (1.0 / M_PI);
  /* LAYERS_OVER: the layers' radiance plus their weight times the base's (the identity
   * without layers, layers.glsl) */
#ifdef GLOSSY_FIT
  /* rough surfaces: the fitted two-lookup lobe (ggx_fit.glsl, core/ggx_fit.py) */
  return LAYERS_OVER(spec * SCREEN_REFLECT(v, n, rough, glossy_fit_radiance(v, n, rough) * ao_specular(cos_i, rough)) + base);
#else
  return LAYERS_OVER(spec * SCREEN_REFLECT(v, n, rough, ggx_prefiltered(reflect(v, n), rough) * ao_specular(cos_i, rough)) + base);
#endif
#elif defined(BRDF_DIFFUSE)
  /* Lambert: albedo E(n) / pi; the report indexes its irradiance (diffuse convolution) map
   * with the normal. */
  return albedo * ao_irradiance(n, albedo) * (1.0 / M_PI); /* AO: ao.glsl */
#elif defined(BRDF_PORCELAIN)
  /* Report sec. 2.2: a diffuse base plus a Fresnel-weighted mirror reflection (air -> ior,
   * F0 = ((ior - 1) / (ior + 1))^2). The base is weighted by the coat's transmittance 1 - F
   * so that no more energy leaves than arrives (core/brdf.py porcelain). */
  float f = fresnel_term(cos_i, 1.0, MAT_IOR);
  vec3 base = albedo * ao_irradiance(n, albedo) * (1.0 / M_PI);
  return (1.0 - f) * base + f * SCREEN_REFLECT(v, n, 0.0, probe_radiance(reflect(v, n)) * ao_specular(cos_i, 0.0));
#else
  return vec3(0.0);
#endif
}
