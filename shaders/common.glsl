// Helpers shared by the kernels. Include with: #include "common.glsl"
#ifndef AUFACE_COMMON_GLSL
#define AUFACE_COMMON_GLSL

// Workgroup index when the host folded a long 1-D grid into x and y (vk::groups_1d):
// kernels compare it with their own group count and return for the tail.
uint flat_group_id() { return gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x; }

#endif
