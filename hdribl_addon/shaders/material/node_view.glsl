/* Shader nodes that read the view: Fresnel and Layer Weight (Cycles kernel/svm/fresnel.h,
 * closure/bsdf_util.h fresnel_dielectric_cos; fp64 twin: core/node_view.py fresnel,
 * layer_weight). Included only by a graph that has one (GRAPH_VIEW, gpu/materials.py
 * mesh_spec); mesh_frag.glsl sets g_V (unit, surface -> eye: Cycles' sd->wi) and g_backfacing
 * (its inside flag) before surface_graph(). A linked Normal input is used as given (Cycles
 * does not normalise it); unlinked, it is sd->N: g_N turned towards the eye on a back face. */

vec3 g_V;
bool g_backfacing;

float node_fresnel_cos(float cos_i, float eta)
{
  float c = abs(cos_i);
  float g = eta * eta - 1.0 + c * c;
  if (g > 0.0) {
    g = sqrt(g);
    float a = (g - c) / (g + c);
    float b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    return 0.5 * a * a * (1.0 + b * b);
  }
  return 1.0; /* total internal reflection */
}

float node_fresnel(float ior, vec3 n)
{
  float eta = max(ior, 1e-5);
  eta = g_backfacing ? 1.0 / eta : eta;
  return node_fresnel_cos(dot(g_V, n), eta);
}

float node_layer_weight_fresnel(float blend, vec3 n)
{
  float eta = max(1.0 - blend, 1e-5);
  eta = g_backfacing ? eta : 1.0 / eta;
  return node_fresnel_cos(dot(g_V, n), eta);
}

float node_layer_weight_facing(float blend, vec3 n)
{
  float f = abs(dot(g_V, n));
  if (blend != 0.5) {
    float b = clamp(blend, 0.0, 1.0 - 1e-5);
    b = b < 0.5 ? 2.0 * b : 0.5 / (1.0 - b);
    f = pow(f, b);
  }
  return 1.0 - f;
}

/* Blender's Bump node (Cycles svm_node_set_bump; core/node_view.py bump): the height h_c here
 * and h_x, h_y at the points dpx, dpy away (the generated code evaluates the height's nodes
 * again at the UVs and attributes moved by the filter width times their screen derivatives,
 * and passes the filter width times dFdx / dFdy of the world position): Mikkelsen's surface
 * gradient with R_x = dpy x N, R_y = N x dpx, det = dpx . R_x; the distance negated on a
 * back face (as Cycles and EEVEE: the height is along the outward normal). */
vec3 node_bump(float strength, float dist, bool invert, float h_c, float h_x, float h_y, vec3 n, vec3 dpx, vec3 dpy)
{
  vec3 rx = cross(dpy, n), ry = cross(n, dpx);
  float det = dot(dpx, rx);
  vec3 surfgrad = (h_x - h_c) * rx + (h_y - h_c) * ry;
  float d = (invert != g_backfacing) ? -dist : dist;
  float s = max(strength, 0.0);
  vec3 m = abs(det) * n - d * sign(det) * surfgrad;
  float len = length(m);
  if (len == 0.0) {
    return n;
  }
  return normalize(s * (m / len) + (1.0 - s) * n);
}
