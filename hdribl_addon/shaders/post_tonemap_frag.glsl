/* Exposure and tone mapping (Jorge & Frishert 2007, eq. 1 and 2); core/tonemap.py is the
 * fp64 reference. exposure = linear multiplier. Output is display-referred linear: Blender's
 * 'Standard' view transform applies the sRGB encoding. */
void main()
{
  vec3 c = texelFetch(hdr, ivec2(gl_FragCoord.xy), 0).rgb * exposure;
#if defined(TONEMAP_REINHARD_RGB)
  c = c / (c + 1.0);
#endif
  out_color = vec4(c, 1.0);
}
