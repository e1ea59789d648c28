/* Background: the probe seen along each pixel's camera ray (core: CameraData.ray_directions). */
void main()
{
  vec2 ndc = uv * 2.0 - 1.0;
  vec4 n = inv_viewproj * vec4(ndc, -1.0, 1.0);
  vec4 f = inv_viewproj * vec4(ndc, 1.0, 1.0);
  vec3 d = normalize(f.xyz / f.w - n.xyz / n.w);
  /* bg_alpha = 0: transparent film, premultiplied (0, 0, 0, 0) */
  out_color = bg_alpha > 0.0 ? vec4(probe_radiance(d), 1.0) : vec4(0.0);
}
