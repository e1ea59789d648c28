/* Full-screen triangle: pos in clip space, uv in [0, 1] over the viewport. */
void main()
{
  uv = pos * 0.5 + 0.5;
  gl_Position = vec4(pos, 0.0, 1.0);
}
