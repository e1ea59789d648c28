/* Surface shading by the probe; the BRDF functions live in brdf.glsl.
 *
 * Inside or outside: the geometric normal from screen-space derivatives of the world
 * position, oriented like the stored (outward) normal, says which side of the surface the eye
 * is on. This ignores winding and gl_FrontFacing, so negative scale and open meshes need no
 * special case; the normal matrix (inverse transpose) keeps normals outward under any
 * transform. Seen from inside (a back face: camera inside a closed mesh, or the far wall of
 * an open or concave one) the shading normal is flipped towards the eye and glass treats the
 * interface as medium -> air. A smooth shading normal that faces slightly away from the eye
 * near the silhouette is kept as is (the BRDFs clamp cos(theta) to [0, 1]).
 *
 * Albedo: the material's colour, or (TEX_COLOR) its Image Texture at the UV, which Blender's
 * image texture already holds in scene-linear values (sRGB images decoded by the sampler). */
void main()
{
#ifdef BRDF_HOLDOUT
  /* holdout: a hole in the image (zero alpha) that still hides what is behind it */
  out_color = vec4(0.0);
#else
  vec3 n = normalize(world_nor);
  /* eye -> surface; cam_pos.w = 0: orthographic camera, cam_pos.xyz = its view direction */
  vec3 v = cam_pos.w > 0.0 ? normalize(world_pos - cam_pos.xyz) : normalize(cam_pos.xyz);
  vec3 ng = cross(dFdx(world_pos), dFdy(world_pos));
  if (dot(ng, n) < 0.0) {
    ng = -ng; /* outward like the stored normal */
  }
  bool inside = dot(ng, v) > 0.0;
  if (inside) {
    n = -n;
  }
#ifdef TEX_COLOR
  vec3 albedo = texture(color_tex, tex_uv).rgb;
#else
  vec3 albedo = color.rgb;
#endif
  out_color = vec4(shade(v, n, inside, albedo), 1.0);
#endif
}
