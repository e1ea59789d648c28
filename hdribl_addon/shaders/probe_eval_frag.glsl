/* Tests and tools: probe_radiance (mode 0) or probe_irradiance (mode 1) at the directions
 * stored in the texels of `dirs` (one per output pixel). */
void main()
{
  vec3 d = texelFetch(dirs, ivec2(gl_FragCoord.xy), 0).xyz;
#ifdef EVAL_IRRADIANCE
  out_color = vec4(probe_irradiance(d), 1.0);
#else
  out_color = vec4(probe_radiance(d), 1.0);
#endif
}
