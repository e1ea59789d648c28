/* BRDFs of the report (Jorge & Frishert 2007, section 2.2). color.rgb = material colour,
 * params.x = ior. One is compiled per shader variant via the BRDF_* define. */
vec3 shade(vec3 v, vec3 n)
{
#if defined(BRDF_MIRROR)
  /* Perfect mirror: the probe in the reflection direction r = v - 2 (n.v) n. */
  return color.rgb * probe_radiance(reflect(v, n));
#else
  return vec3(0.0);
#endif
}
