/* Meshes: object -> world with the instance's matrices (ObjectBlock), world -> clip. */
void main()
{
  vec4 wp = obj.model * vec4(pos, 1.0);
  world_pos = wp.xyz;
  world_nor = mat3(obj.normal_matrix) * nor;
  gl_Position = viewproj * wp;
#ifdef TEX_COLOR
  tex_uv = uv; /* the mesh's default UV map (gpu/pipeline.py mesh_spec) */
#endif
}
