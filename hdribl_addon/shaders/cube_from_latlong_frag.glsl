/* Fill the probe cube (a 6-face atlas, face f in rows [f n, (f + 1) n)) from a
 * latitude-longitude image (core/cubemap.py cube_from_equirect): bilinear on texel centres,
 * wrapping in u, clamping in v, done with texelFetch because Python-made textures clamp.
 * The probe rotation about Z is baked in (lookup direction = Rz(rotation) * d, as Blender's
 * Mapping node does). probe_encode() (rgbe.glsl) stores the storage format. */
vec3 fetch_latlong(ivec2 p, ivec2 size)
{
  p.x = (p.x % size.x + size.x) % size.x;
  p.y = clamp(p.y, 0, size.y - 1);
  return texelFetch(src, p, 0).rgb;
}

vec3 sample_latlong(vec3 d)
{
  ivec2 size = textureSize(src, 0);
  vec2 uv = dir_to_equirect(d);
  vec2 xy = uv * vec2(size) - 0.5;
  vec2 f = floor(xy);
  vec2 w = xy - f;
  ivec2 p = ivec2(f);
  vec3 a = fetch_latlong(p, size);
  vec3 b = fetch_latlong(p + ivec2(1, 0), size);
  vec3 c = fetch_latlong(p + ivec2(0, 1), size);
  vec3 e = fetch_latlong(p + ivec2(1, 1), size);
  return mix(mix(a, b, w.x), mix(c, e, w.x), w.y);
}

void main()
{
  ivec2 px = ivec2(gl_FragCoord.xy);
  int face = px.y / face_size;
  vec2 st = (vec2(px.x, px.y - face * face_size) + 0.5) / float(face_size);
  vec3 d = rotate_z(normalize(cube_face_dir(face, st)), rotation);
  out_color = probe_encode(sample_latlong(d));
}
