/* Meshes: object -> world with the instance's matrices, world -> clip; the attributes a
 * material's node graph reads passed on (gpu/materials.py mesh_spec: GRAPH_UV<k>, GRAPH_COL<k>,
 * GRAPH_TANGENT). The matrices come from the instance's ObjectBlock, or (INSTANCED: a group of
 * instances in one draw, gpu/instancing.py) from the 8 texels of instance gl_InstanceID in
 * instance_matrices: the model matrix's four columns, then the normal matrix's. */
void main()
{
#ifdef INSTANCED
  ivec2 at = ivec2((gl_InstanceID % INSTANCES_PER_ROW) * 8, gl_InstanceID / INSTANCES_PER_ROW);
  mat4 model = mat4(texelFetch(instance_matrices, at, 0), texelFetch(instance_matrices, at + ivec2(1, 0), 0),
                    texelFetch(instance_matrices, at + ivec2(2, 0), 0), texelFetch(instance_matrices, at + ivec2(3, 0), 0));
  mat3 normal_m = mat3(texelFetch(instance_matrices, at + ivec2(4, 0), 0).xyz,
                       texelFetch(instance_matrices, at + ivec2(5, 0), 0).xyz,
                       texelFetch(instance_matrices, at + ivec2(6, 0), 0).xyz);
#else
  mat4 model = obj.model;
  mat3 normal_m = mat3(obj.normal_matrix);
#endif
  vec4 wp = model * vec4(pos, 1.0);
  world_pos = wp.xyz;
  world_nor = normal_m * nor;
  gl_Position = viewproj * wp;
#ifdef GRAPH_OBJECT
  v_obj_pos = pos; /* Texture Coordinate Object / Normal: object space, as the mesh stores them */
  v_obj_nor = nor;
#endif
#ifdef GRAPH_UV0
  v_uv0 = uv0; /* the UV maps the graph reads (gpu/pipeline.py _MeshBatches) */
#endif
#ifdef GRAPH_UV1
  v_uv1 = uv1;
#endif
#ifdef GRAPH_UV2
  v_uv2 = uv2;
#endif
#ifdef GRAPH_UV3
  v_uv3 = uv3;
#endif
#ifdef GRAPH_COL0
  v_col0 = col0; /* colour (and other) attributes, RGBA per corner */
#endif
#ifdef GRAPH_COL1
  v_col1 = col1;
#endif
#ifdef GRAPH_COL2
  v_col2 = col2;
#endif
#ifdef GRAPH_COL3
  v_col3 = col3;
#endif
#ifdef GRAPH_TANGENT
  /* The tangent frame in world space (core/textures.py world_tangent): the object's MikkTSpace
   * tangent through the model matrix, made orthogonal to the unit world normal and normalised
   * (Gram-Schmidt), so the Normal Map's strength does not depend on the object's scale (a
   * scaled tangent against a unit normal tilts the map's slopes by the scale: 96 % off Cycles
   * at scale 0.01 before). M t is orthogonal to the normal matrix's normal whenever t is to the
   * object normal, so the normalisation removes the scale and Gram-Schmidt only straightens a
   * tangent that was not orthogonal. A mirroring transform (det < 0) flips the bitangent's
   * handedness, as MikkTSpace on the mirrored mesh would. */
  mat3 m3 = mat3(model);
  float ln = length(world_nor);
  vec3 n = ln > 0.0 ? world_nor / ln : vec3(0.0, 0.0, 1.0);
  vec3 t = m3 * tan.xyz;
  vec3 g = t - dot(t, n) * n;
  float lg = length(g), lt = length(t);
  vec3 unit = lg > 1e-20 ? g / lg : (lt > 1e-20 ? t / lt : vec3(1.0, 0.0, 0.0));
  world_tan = vec4(unit, determinant(m3) < 0.0 ? -tan.w : tan.w);
#endif
}
