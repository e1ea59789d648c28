/* Screen-space reflections and refraction in the mesh shader (issue 28): the hook of brdf.glsl.
 * core/ssr.py is the fp64 statement of every line here (march, lobe_directions, roughness_fade).
 *
 * ssr_color / ssr_depth: the frame's HDR colour and linear view depth (core/ssr.py
 * BACKGROUND_DEPTH where no mesh is) copied after the opaque draws of this scene pass
 * (gpu/ssr.py, shaders/ssr/ssr_copy_frag.glsl), at its size and with its projection (viewproj,
 * jitter included). sblock: size = (w, h, 1 / w, 1 / h), depth_row = world -> view depth,
 * params = (thickness, max distance, max roughness, 0).
 *
 * brdf.glsl calls SCREEN_REFLECT(v, n, roughness, probe value) where it reads the probe in a
 * reflected direction, and SCREEN_REFRACT(x, d, roughness, probe value) where glass reads it
 * along a transmitted ray; without this file both are the probe value itself. */

float ssr_depth_at(vec2 uv)
{
  ivec2 p = clamp(ivec2(floor(uv * sblock.size.xy)), ivec2(0), ivec2(sblock.size.xy) - 1);
  return texelFetch(ssr_depth, p, 0).r;
}

/* The ray x + t d through the depth copy (core/ssr.py march): the hit's weight (edge fade; 0
 * for a miss) and its screen position uv_hit. */
float ssr_march(vec3 x, vec3 d, out vec2 uv_hit)
{
  uv_hit = vec2(0.5);
  vec4 h0 = viewproj * vec4(x, 1.0);
  vec4 hd = viewproj * vec4(d, 0.0);
  float z0 = dot(sblock.depth_row, vec4(x, 1.0));
  float zd = dot(sblock.depth_row.xyz, d);
  float len = sblock.params.y;
  if (hd.w < 0.0) {
    len = min(len, 0.9 * h0.w / -hd.w); /* stay in front of the eye: w1 >= 0.1 w0 */
  }
  vec4 h1 = h0 + len * hd;
  float z1 = z0 + len * zd;
  vec2 s0 = h0.xy / h0.w;
  vec2 ds = h1.xy / h1.w - s0;
  float u_max = 1.0; /* the segment clipped to the screen */
  if (ds.x > 0.0) {
    u_max = min(u_max, (1.0 - s0.x) / ds.x);
  }
  else if (ds.x < 0.0) {
    u_max = min(u_max, (-1.0 - s0.x) / ds.x);
  }
  if (ds.y > 0.0) {
    u_max = min(u_max, (1.0 - s0.y) / ds.y);
  }
  else if (ds.y < 0.0) {
    u_max = min(u_max, (-1.0 - s0.y) / ds.y);
  }
  float full_px = length(ds * 0.5 * sblock.size.xy);
  float du = max(u_max / float(SSR_STEPS), 1.0 / max(full_px, 1e-30)); /* at least a pixel */
  float k0 = 1.0 / h0.w, k1 = 1.0 / h1.w;
  float zk0 = z0 * k0, zk1 = z1 * k1; /* z / w and 1 / w are affine in screen space */
  float z_prev = z0;
  float hit_u = -1.0;
  for (int i = 1; i <= SSR_STEPS; i++) {
    float u = float(i) * du;
    if (u > u_max) {
      break;
    }
    float z = (zk0 + u * (zk1 - zk0)) / (k0 + u * (k1 - k0));
    float zs = ssr_depth_at((s0 + u * ds) * 0.5 + 0.5);
    /* behind the buffer by less than its thickness plus the step's own depth span */
    if (z - zs > SSR_DEPTH_BIAS * zs && z - zs <= sblock.params.x + abs(z - z_prev)) {
      hit_u = u;
      break;
    }
    z_prev = z;
  }
  if (hit_u < 0.0) {
    return 0.0;
  }
  float lo = hit_u - du, hi = hit_u; /* bisection between the last two steps */
  for (int j = 0; j < SSR_REFINE; j++) {
    float mid = 0.5 * (lo + hi);
    float zm = (zk0 + mid * (zk1 - zk0)) / (k0 + mid * (k1 - k0));
    float zsm = ssr_depth_at((s0 + mid * ds) * 0.5 + 0.5);
    if (zm - zsm > SSR_DEPTH_BIAS * zsm) {
      hi = mid;
    }
    else {
      lo = mid;
    }
  }
  uv_hit = (s0 + hi * ds) * 0.5 + 0.5;
  vec2 e = min(uv_hit, 1.0 - uv_hit);
  return clamp(min(e.x, e.y) / SSR_EDGE_FADE, 0.0, 1.0);
}

/* the weight of a surface of roughness r (core/ssr.py roughness_fade) */
float ssr_roughness_fade(float r)
{
  return clamp(2.0 - 2.0 * r / sblock.params.z, 0.0, 1.0);
}

/* one ray's contribution w (L_hit - fallback) */
vec3 ssr_ray(vec3 x, vec3 d, vec3 fallback)
{
  vec2 uv;
  float w = ssr_march(x, d, uv);
  return w * (textureLod(ssr_color, uv, 0.0).rgb - fallback);
}

#ifdef SSR_REFLECT
/* The reflected radiance of a surface (v: eye -> surface, n: shading normal on the eye's side):
 * the probe's ``fallback`` plus the mean of the lobe rays' differences (core/ssr.py module
 * docstring). SSR_LOBE_RAYS == 1: the mirror direction. */
vec3 ssr_reflect(vec3 v, vec3 n, float rough, vec3 fallback)
{
  float fade = ssr_roughness_fade(rough);
#if SSR_LOBE_RAYS == 1
  return fallback + fade * ssr_ray(world_pos, reflect(v, n), fallback);
#else
  /* an orthonormal frame around n (Duff et al. 2017, "Building an Orthonormal Basis, Revisited") */
  float s = n.z >= 0.0 ? 1.0 : -1.0;
  float a = -1.0 / (s + n.z);
  float b = n.x * n.y * a;
  vec3 t1 = vec3(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
  vec3 t2 = vec3(b, s + n.y * n.y * a, -n.y);
  float alpha2 = rough * rough * rough * rough;
  const float xi2[SSR_LOBE_RAYS] = SSR_XI2;
  vec3 acc = vec3(0.0);
  for (int i = 0; i < SSR_LOBE_RAYS; i++) {
    float xi1 = (float(i) + 0.5) / float(SSR_LOBE_RAYS);
    float cos_t = sqrt((1.0 - xi1) / (1.0 + (alpha2 - 1.0) * xi1));
    float sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
    float phi = 2.0 * M_PI * xi2[i];
    vec3 h = t1 * (sin_t * cos(phi)) + t2 * (sin_t * sin(phi)) + n * cos_t;
    vec3 l = reflect(v, h);
    acc += dot(l, n) > 0.0 ? ssr_ray(world_pos, l, fallback) : vec3(0.0);
  }
  return fallback + (fade / float(SSR_LOBE_RAYS)) * acc;
#endif
}
#define SCREEN_REFLECT(v, n, rough, fallback) ssr_reflect(v, n, rough, fallback)
#endif

#ifdef SSR_REFRACT
/* what a transmitted ray x + t d sees: the opaque scene behind the glass, else the probe */
vec3 ssr_refract(vec3 x, vec3 d, float rough, vec3 fallback)
{
  return fallback + ssr_roughness_fade(rough) * ssr_ray(x, d, fallback);
}
#define SCREEN_REFRACT(x, d, rough, fallback) ssr_refract(x, d, rough, fallback)
#endif
