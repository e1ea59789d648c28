/* Surface shading by the probe; the BRDF functions live in brdf.glsl. */
void main()
{
  vec3 n = normalize(world_nor);
  vec3 v = normalize(world_pos - cam_pos.xyz); /* eye -> surface */
  /* Normals face the eye (open meshes, back faces); independent of winding, so negative
   * scale needs no special case. */
  if (dot(n, v) > 0.0) {
    n = -n;
  }
  out_color = vec4(shade(v, n), 1.0);
}
