/* Shader nodes that read the view: Fresnel and Layer Weight (Cycles kernel/svm/fresnel.h,
 * closure/bsdf_util.h fresnel_dielectric_cos; fp64 twin: core/node_ops.py fresnel,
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
