/* A Light Probe > Sphere captured from the scene (issue 28; core/light_probe.py is the fp64
 * statement of every function here, gpu/light_probes.py builds the variant).
 *
 * The variant has the world probe's lookups (probe_radiance, probe_irradiance, ggx_prefiltered)
 * and, before this file, a copy of them with every name prefixed lp_ that reads the local
 * probe's textures (lp_env, lp_irr, lp_pref; gpu/light_probes.py local_source). This file
 * defines the blended lookups and then renames the world's names to them, so every call after
 * it (ggx_fit.glsl, ao.glsl, brdf.glsl, glass_two.glsl, mesh_frag.glsl) reads
 * mix(world, local, w) with w the probe's influence at the fragment (world_pos) and the
 * reflection directions parallax-corrected to the probe's sphere or box.
 * lpblock: LocalProbeBlock (influence and parallax matrices: world -> unit frame; position;
 * params = (1 / falloff, influence is a box, parallax is a box, 0)).
 * LOCAL_PROBE_INSIDE (an instance whose whole box has weight 1): the local lookups alone, the
 * same values (mix(a, b, 1) = b) without the world's lookup. */

float lp_weight(vec3 p_world)
{
  vec3 p = (lpblock.influence * vec4(p_world, 1.0)).xyz;
  float k = lpblock.params.x;
  if (lpblock.params.y > 0.5) {
    vec3 a = clamp((1.0 - abs(p)) * k, 0.0, 1.0);
    return min(a.x, min(a.y, a.z));
  }
  return clamp((1.0 - length(p)) * k, 0.0, 1.0);
}

/* the hit of the ray P + t R with the unit sphere or box of the parallax frame, seen from the
 * probe (core/light_probe.py parallax_direction) */
vec3 lp_parallax(vec3 p_world, vec3 r_world, float roughness)
{
  vec3 o = (lpblock.parallax * vec4(p_world, 1.0)).xyz;
  vec3 r = mat3(lpblock.parallax) * r_world;
  float t;
  if (lpblock.params.z > 0.5) {
    vec3 safe = mix(vec3(1e-30), r, greaterThan(abs(r), vec3(1e-30)));
    vec3 tt = max((1.0 - o) / safe, (-1.0 - o) / safe);
    t = max(min(tt.x, min(tt.y, tt.z)), 0.0);
  }
  else {
    float a = dot(r, r);
    float b = dot(o, r);
    float c = dot(o, o) - 1.0;
    float disc = b * b - a * c;
    t = disc >= 0.0 ? max((-b + sqrt(max(disc, 0.0))) / max(a, 1e-30), 0.0) : 0.0;
  }
  vec3 hit = p_world + r_world * t - lpblock.position.xyz;
  float f = clamp(2.0 * roughness - 1.0, 0.0, 1.0);
  return mix(hit, r_world, f * f);
}

#ifdef LOCAL_PROBE_INSIDE
#define LP_BLEND(world, local) (local)
#else
#define LP_BLEND(world, local) mix(world, local, lp_weight(world_pos))
#endif

vec3 local_probe_radiance(vec3 d)
{
  return LP_BLEND(probe_radiance(d), lp_probe_radiance(lp_parallax(world_pos, d, 0.0)));
}

#ifdef LOCAL_PROBE_IRRADIANCE
vec3 local_probe_irradiance(vec3 n)
{
  return LP_BLEND(probe_irradiance(n), lp_probe_irradiance(n));
}
#define probe_irradiance local_probe_irradiance
#endif

#ifdef LOCAL_PROBE_GLOSSY
vec3 local_ggx_prefiltered(vec3 d, float roughness)
{
  return LP_BLEND(ggx_prefiltered(d, roughness), lp_ggx_prefiltered(lp_parallax(world_pos, d, roughness), roughness));
}
#define ggx_prefiltered local_ggx_prefiltered
#endif

#define probe_radiance local_probe_radiance
