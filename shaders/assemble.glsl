// Shared by assemble*.comp: the push-constant block and the model layout (face_model.h).
// Mirrored by ops/assemble.cpp (AssemblePush, static_assert on its size).
// (assemble_bwd_partial.comp has its own push block and includes vertex_block.glsl directly.)
layout(push_constant) uniform AssemblePush {
  uint B;  // images
  uint V;  // vertices
  uint N;  // identity modes
  uint M;  // expression shapes
  uint K;  // AUs
} p;

#include "vertex_block.glsl"
