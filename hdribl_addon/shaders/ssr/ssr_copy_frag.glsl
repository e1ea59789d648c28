/* The scene pass's colour and linear view depth, copied for the screen-space rays (gpu/ssr.py,
 * shaders/material/ssr.glsl): depth d in [0, 1] -> ndc = 2 d - 1 -> view depth
 * -(P23 - ndc P33) / (ndc P32 - P22) (core/ssr.py linear_depth; proj_z = (P22, P23, P32, P33));
 * BACKGROUND_DEPTH where nothing was drawn (d = 1). */
void main()
{
  ivec2 p = ivec2(gl_FragCoord.xy);
  out_color = texelFetch(scene_color, p, 0);
  float d = texelFetch(scene_depth, p, 0).r;
  float ndc = 2.0 * d - 1.0;
  float z = -(proj_z.y - ndc * proj_z.w) / (ndc * proj_z.z - proj_z.x);
  out_depth = vec4(d >= 1.0 ? SSR_BACKGROUND_DEPTH : z, 0.0, 0.0, 0.0);
}
