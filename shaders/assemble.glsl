// Shared by assemble*.comp: the push-constant block and the model layout (face_model.h).
// Mirrored by ops/assemble.cpp (AssemblePush, static_assert on its size).
// (A kernel with its own push block defines ASSEMBLE_OWN_PUSH before including this.)
#ifndef ASSEMBLE_OWN_PUSH
layout(push_constant) uniform AssemblePush {
  uint B;  // images
  uint V;  // vertices
  uint N;  // identity modes
  uint M;  // expression shapes
  uint K;  // AUs
} p;
#endif

#include "vertex_block.glsl"
