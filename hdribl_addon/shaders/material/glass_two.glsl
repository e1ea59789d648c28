/* GLASS through two interfaces (Wyman 2005, image space), brdf.glsl's GLASS variant with
 * GLASS_TWO_INTERFACE; core/glass.py is the fp64 statement of every line here.
 *
 * back: the back-face pass (glass_back_frag.glsl, gpu/pipeline.py _back_face_pass) at this
 * pass's size and projection: per pixel the outward normal of the nearest back face (xyz) and
 * its distance s along the pixel's eye ray (w; core/glass.py back_face_distance), or
 * (0, 0, 0, GLASS_BACK_EMPTY) where no back face of a two-interface glass mesh was drawn.
 * viewproj (the scene pass's own, jitter included) maps a world point to its pixel there;
 * back_rect (x0, y0, x1, y1; x1, y1 exclusive) holds the texels this frame's pass wrote or
 * cleared with every bilinear neighbour (the pass is scissored to the glass's screen bounds). */

#define GLASS_BACK_EMPTY 1e30 /* core/glass.py BACK_EMPTY */

/* The back-face point at distance s on the eye ray through the world point x: the eye plus
 * s times the ray's unit direction (perspective), or x moved along the view direction k to
 * s = B.k (orthographic; cam_pos = (k, 0)) (core/glass.py back_face_point). */
vec3 glass_back_point(vec3 x, float s)
{
  if (cam_pos.w > 0.0) {
    return cam_pos.xyz + s * normalize(x - cam_pos.xyz);
  }
  vec3 k = normalize(cam_pos.xyz);
  return x + (s - dot(x, k)) * k;
}

/* The back face behind uv, where the world point x projects: nearest and, where the four
 * texels around uv are all covered, bilinear data (two reads of one texture); false when the
 * nearest texel holds no back face. An uncovered texel's GLASS_BACK_EMPTY outweighs any
 * distance for any bilinear weight above ~1e-15, so w < 1e15 says all four are covered. */
bool glass_back_at(vec2 uv, vec3 x, out vec3 pos, out vec3 nor)
{
  vec2 q = floor(uv * vec2(textureSize(back, 0)));
  if (!(all(greaterThanEqual(q, back_rect.xy)) && all(lessThan(q, back_rect.zw)))) {
    return false; /* outside the pass's texels (or the target; a NaN uv too) */
  }
  vec4 p = texelFetch(back, ivec2(q), 0);
  if (p.w > 0.5 * GLASS_BACK_EMPTY) {
    return false;
  }
  vec4 l = textureLod(back, uv, 0.0);
  /* every texel of the bilinear footprint covered, and normals that do not cancel (a thin edge) */
  vec4 b = (l.w < 1e15 && dot(l.xyz, l.xyz) > 1e-4) ? l : p;
  pos = glass_back_point(x, b.w);
  nor = normalize(b.xyz);
  return true;
}

/* The exit point of the refracted ray p + d t: fixed-point steps d <- |B(p + d t) - p| from
 * Wyman's d_V = |B(this pixel) - p| (core/glass.py); false when this pixel shows no back face
 * (an open mesh), so the caller falls back to the single interface. The clip position of
 * p + d t is cp + d ct, linear in d. */
vec3 glass_exit_point = vec3(0.0); /* where glass_exit left the mesh (SCREEN_REFRACT's ray start) */

bool glass_exit(vec3 p, vec3 t, out vec3 m)
{
  vec3 b;
  vec2 size = vec2(textureSize(back, 0));
  if (!glass_back_at(gl_FragCoord.xy / size, p, b, m)) {
    return false;
  }
  float d = length(b - p);
  glass_exit_point = b;
  vec4 cp = viewproj * vec4(p, 1.0);
  vec4 ct = viewproj * vec4(t, 0.0);
  for (int i = 0; i < GLASS_EXIT_STEPS; i++) {
    vec4 c = cp + d * ct;
    vec3 bi, mi;
    if (c.w <= 0.0 || !glass_back_at(c.xy / c.w * 0.5 + 0.5, p + d * t, bi, mi)) {
      break; /* left the silhouette: keep the last exit found */
    }
    d = length(bi - p);
    m = mi;
    glass_exit_point = bi;
  }
  return true;
}

/* Front face seen from air: F1 L(r1) + (1 - F1) color [(1 - F2) L(t2) + F2 L2], the internally
 * reflected L2 followed for one more chord of the exit's local sphere (next exit normal
 * m2 = m + 2 cos_2 r2, the same angle again); F2 = 1 and L2 = L(r2) under total internal
 * reflection at the exit (core/glass.py two_interface). Seen from inside (``inside``: n is
 * already turned towards the eye) the single interface medium -> air, brdf.glsl's GLASS:
 * F L(r) + (1 - F) color L(t), F = 1 under total internal reflection. */
vec3 glass_two_interface(vec3 v, vec3 n, bool inside, vec3 albedo)
{
  float ior = MAT_IOR;
  float n1 = inside ? ior : 1.0;
  float n2 = inside ? 1.0 : ior;
  float eta = n1 / n2;
  float cos_i = clamp(-dot(n, v), 0.0, 1.0);
  float k1 = 1.0 - eta * eta * (1.0 - cos_i * cos_i); /* < 0: total internal reflection (inside only) */
  float f1 = k1 < 0.0 ? 1.0 : fresnel_term(cos_i, n1, n2);
  vec3 r1 = reflect(v, n);
  vec3 lr = SCREEN_REFLECT(v, n, MAT_GLASS_ROUGHNESS, glass_radiance(r1, false)); /* ssr.glsl */
  vec3 t = k1 < 0.0 ? r1 : refract(v, n, eta); /* r1: a finite direction, weight 1 - F1 = 0 */
  vec3 m = vec3(0.0);
  bool exits = !inside && glass_exit(world_pos, t, m);
  vec3 mi = -m; /* the exit's normal on the ray's side */
  float cos_2 = clamp(-dot(mi, t), 0.0, 1.0);
  vec3 r2 = reflect(t, mi);
  float k = 1.0 - ior * ior * (1.0 - cos_2 * cos_2);
  bool through = exits && k >= 0.0; /* leaves the glass at the exit (no total internal reflection) */
  /* One set of lookups for every case (a shader runs every branch on lanes masked off, so
   * branches with their own lookups cost them all): inner = a L(d1) + f2 [(1 - f2) L(d2) + f2 L(d3)]
   * with f2 = 0, a = 1 and d1 = t (no exit found, or seen from inside: the single interface)
   * or r2 (total internal reflection: F2 = 1, L2 = L(r2)); d2, d3 are then d1, a finite
   * lookup multiplied by 0. */
  float f2 = through ? fresnel_term(cos_2, ior, 1.0) : 0.0;
  vec3 m2 = -(m + 2.0 * cos_2 * r2); /* the next exit's normal on the ray's side */
  vec3 d1 = through ? refract(t, mi, ior) : (exits ? r2 : t);
  vec3 d2 = through ? refract(r2, m2, ior) : d1;
  vec3 d3 = through ? reflect(r2, m2) : d1;
  vec3 l2 = (1.0 - f2) * glass_radiance(d2, true) + f2 * glass_radiance(d3, true);
  /* the ray that leaves (d1) reads the opaque scene behind, from the exit point (or from this
   * surface without an exit) (ssr.glsl SCREEN_REFRACT; the probe without SSR); an internally
   * reflected d1 stays inside the glass: the probe only (a roughness past every fade) */
  vec3 l1 = SCREEN_REFRACT(exits ? glass_exit_point : world_pos, d1,
                           (exits && !through) ? 1e3 : MAT_TRANSMISSION_ROUGHNESS, glass_radiance(d1, true));
  vec3 inner = (through ? 1.0 - f2 : 1.0) * l1 + f2 * l2;
  return f1 * lr + (1.0 - f1) * albedo * inner;
}
