// Helpers shared by the kernels. Include with: #include "common.glsl"
#ifndef AUFACE_COMMON_GLSL
#define AUFACE_COMMON_GLSL

// Workgroup index when the host folded a long 1-D grid into x and y (vk::groups_1d):
// kernels compare it with their own group count and return for the tail.
uint flat_group_id() { return gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x; }

// x / d for a runtime divisor d through its float reciprocal inv_d = 1 / d: integer
// division is slow when vectorised (lavapipe emulates it lane by lane). Exact for
// x < 2^21: the rounding error of (x + 0.5) inv_d stays below the 0.5 / d margin.
uint fdiv(uint x, float inv_d) { return uint((float(x) + 0.5) * inv_d); }

#endif
