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
 * Albedo: the material's colour, or (GRAPH_COLOR) its node graph's (surface_inputs.glsl,
 * generated surface_graph(): image textures, vertex colours and the nodes between them, in
 * scene-linear values). The graph's other outputs: alpha clip (GRAPH_ALPHA: no fragment where
 * alpha < threshold, so the background or what is behind shows exactly), the normal
 * (GRAPH_NORMAL, a Normal Map node's, before the inside flip), roughness and metallic (GLOSSY),
 * and emission (EMISSION: colour or graph x strength, added to the BRDF's radiance). */
void main()
{
#ifdef USE_GRAPH
  g_N = normalize(world_nor);
#ifdef GRAPH_TANGENT
  g_T = world_tan;
#else
  g_T = vec4(1.0, 0.0, 0.0, 1.0);
#endif
#ifdef GRAPH_VIEW
  { /* Fresnel, Layer Weight (node_view.glsl): the eye direction and the inside flag below */
    vec3 v0 = cam_pos.w > 0.0 ? normalize(world_pos - cam_pos.xyz) : normalize(cam_pos.xyz);
    vec3 ng0 = cross(dFdx(world_pos), dFdy(world_pos));
    g_backfacing = dot(ng0, g_N) < 0.0 ? dot(ng0, v0) < 0.0 : dot(ng0, v0) > 0.0;
    g_V = -v0;
  }
#endif
  surface_graph();
#endif
#if defined(GRAPH_ALPHA) && !defined(ALPHA_BLEND)
  if (g_alpha < mblock.misc.x) {
    discard;
  }
#endif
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
#ifdef GRAPH_NORMAL
  n = g_normal;
#endif
  if (inside) {
    n = -n;
  }
  /* ambient occlusion (ao.glsl): this fragment's visibility and bent normal */
  ao_fetch(n, inside ? -normalize(world_nor) : normalize(world_nor));
#if defined(SHADOW_CATCHER)
  vec3 albedo = vec3(1.0); /* a catcher's own colour never shows (its variant declares none) */
#elif defined(GRAPH_COLOR)
  vec3 albedo = g_color;
#else
  vec3 albedo = color.rgb;
#endif
#ifdef SHADOW_CATCHER
  /* Cycles' shadow catcher: the background behind the surface (the camera ray's probe
   * radiance), times the ratio of the light this white diffuse receives with the other objects'
   * shadows and occlusion to the light it would receive without them, per channel; with Film >
   * Transparent the darkening is the alpha over black instead (one minus the ratio's luminance),
   * so the render composites over the probe's photograph. An unoccluded catcher is invisible. */
  vec3 e_lit = ao_irradiance(n, vec3(1.0));
  vec3 e_open = probe_irradiance(n);
#ifdef DIRECT_LIGHTS
  e_lit += direct_lights(v, n, normalize(inside ? -ng : ng), vec3(1.0)) * M_PI;
  e_open += direct_lights_unshadowed(v, n, vec3(1.0)) * M_PI;
#endif
  vec3 ratio = clamp(e_lit / max(e_open, vec3(1e-20)), 0.0, 1.0);
#ifdef SHADOW_CATCHER_TRANSPARENT
  const vec3 luma = vec3(0.2126, 0.7152, 0.0722);
  float open_l = dot(e_open, luma);
  float shadow = open_l > 1e-20 ? 1.0 - clamp(dot(e_lit, luma) / open_l, 0.0, 1.0) : 0.0;
  out_color = vec4(0.0, 0.0, 0.0, shadow);
#else
  out_color = vec4(probe_radiance(v) * ratio, 1.0);
#endif
  return;
#endif
  vec3 radiance = shade(v, n, inside, albedo);
#ifdef DIRECT_LIGHTS
  /* the probe's lights and the Sun lamps, shadowed (shadow.glsl) */
  radiance += LAYERS_BELOW(direct_lights(v, n, normalize(inside ? -ng : ng), albedo)); /* layers.glsl */
#endif
#ifdef EMISSION
#ifdef GRAPH_EMISSION
  radiance += LAYERS_BELOW(g_emission * mblock.emission.rgb);
#else
  radiance += LAYERS_BELOW(mblock.emission.rgb);
#endif
#endif
#ifdef ALPHA_BLEND
  /* alpha blend (gpu/blend_pass.py): premultiplied, over what the opaque draws left */
#ifdef GRAPH_ALPHA
  float a = clamp(g_alpha, 0.0, 1.0);
#else
  float a = clamp(mblock.misc.y, 0.0, 1.0);
#endif
  out_color = vec4(radiance * a, a);
#else
  out_color = vec4(radiance, 1.0);
#endif
#endif
}
