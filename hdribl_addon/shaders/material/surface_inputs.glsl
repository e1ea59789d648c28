/* Material inputs from the material's node graph (gpu/nodegraph_glsl.py generates
 * surface_graph() after this file; fp64 statement: core/nodegraph.py evaluate). The graph
 * reads the MaterialBlock's constant rows (GRAPH_CONST), its images (img0 ..: Blender's image
 * textures, mipmapped, trilinear and repeat, scene-linear: an sRGB image decodes in the
 * sampler, a Non-Color one is read as stored), its UV maps and attributes (v_uv<k>, v_col<k>)
 * and, for Normal Map nodes, g_N and g_T, which mesh_frag.glsl sets before calling it.
 *
 * SURFACE_ROUGHNESS / SURFACE_METALLIC: what brdf.glsl's GLOSSY reads when the graph gives them. */

#ifdef USE_GRAPH
#define GRAPH_CONST(row) mblock.g[row]
vec3 g_N;    /* unit interpolated world normal */
vec4 g_T;    /* world tangent (xyz) and bitangent sign (w), mesh_vert.glsl */
vec3 g_color;
float g_roughness;
float g_metallic;
vec3 g_emission;
float g_alpha;
vec3 g_normal;
vec3 g_coat_normal; /* Principled Coat Normal (layers.glsl) */

/* Blender's Normal Map node, tangent space (Cycles svm_node_normal_map; core/textures.py
 * normal_map): c = 2 rgb - 1, B = sign (N x T), N' = normalize(c.x T + c.y B + c.z N) with the
 * interpolated world tangent T (unit at the vertices); strength s: normalize(N + s (N' - N)).
 * n: unit interpolated normal (world), t: world_tan (xyz tangent, w bitangent sign). */
vec3 normal_mapped(vec3 n, vec4 t, vec3 rgb, float strength)
{
  vec3 c = 2.0 * rgb - 1.0;
  vec3 b = t.w * cross(n, t.xyz);
  vec3 m = c.x * t.xyz + c.y * b + c.z * n;
  float len = length(m);
  m = len > 1e-20 ? m / len : n;
  float s = max(strength, 0.0);
  if (s != 1.0) {
    vec3 q = n + s * (m - n);
    float lq = length(q);
    m = lq > 1e-20 ? q / lq : n;
  }
  return m;
}
#endif

#ifdef GRAPH_ROUGHNESS
#define SURFACE_ROUGHNESS g_roughness
#endif
#ifdef GRAPH_METALLIC
#define SURFACE_METALLIC g_metallic
#endif
