/* Tests and tools: probe_radiance (mode 0) or probe_irradiance (mode 1) at the directions
 * stored in the texels of `dirs` (one per output pixel), times eval_scale (1: a push constant
 * in use keeps Blender 5.1+ sampler binding right, gpu/shader_lib.py _check_bindable). */
void main()
{
  vec3 d = texelFetch(dirs, ivec2(gl_FragCoord.xy), 0).xyz;
#ifdef EVAL_IRRADIANCE
  out_color = vec4(eval_scale * probe_irradiance(d), 1.0);
#else
  out_color = vec4(eval_scale * probe_radiance(d), 1.0);
#endif
}
