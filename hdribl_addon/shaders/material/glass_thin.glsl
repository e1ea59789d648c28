/* Thin-walled glass (GLASS_THIN: an open mesh's two-interface glass, or Glass Model Thin Walled;
 * gpu/materials.py on_mesh). fp64 statement: core/glass.py thin_walled. A pane of no thickness:
 * the light crosses two parallel interfaces without a net bend, and the pane's internal
 * reflections sum to R = 2F / (1 + F), T = (1 - F) / (1 + F) (F at the incidence angle, air ->
 * ior; the same from either side), the colour tinting the transmission:
 * L = R L(reflect(v, n)) + T albedo L(v). */
vec3 glass_thin(vec3 v, vec3 n, vec3 albedo)
{
  float cos_i = clamp(-dot(n, v), 0.0, 1.0);
  float f = fresnel_term(cos_i, 1.0, MAT_IOR);
  return (2.0 * f / (1.0 + f)) * glass_radiance(reflect(v, n), false)
         + ((1.0 - f) / (1.0 + f)) * albedo * glass_radiance(v, true);
}
