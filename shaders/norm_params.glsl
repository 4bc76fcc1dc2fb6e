// Normalisation geometry shared by norm_*.comp (engine/nn/norm.cpp NormPush).
// Activations are NCHW with HW = H*W. A "unit" is one set of elements normalised together:
//   batch norm:  unit c  = {(n, c, p) : all n, p}           (units = C)
//   group norm:  unit (n, g) = {(n, c, p) : c in group g}   (units = N*G)
// Unit u = (u_hi, u_lo) with u_lo < units_lo; its elements are `outer` runs of `inner`
// contiguous floats starting at u_hi*stride_hi + u_lo*stride_lo + o*stride_outer.
#ifndef AUFACE_NORM_PARAMS_GLSL
#define AUFACE_NORM_PARAMS_GLSL
layout(push_constant) uniform NormP {
  uint N, C, HW, G;               // G = 0: batch norm; else group norm with G groups
  uint units, units_lo, stride_hi, stride_lo, outer, stride_outer, inner;
  float eps, momentum;
  uint training, relu, update_running;
} p;
uint unit_of(uint n, uint c) { return p.G == 0u ? c : n * p.G + c / (p.C / p.G); }
uint unit_base(uint u) { return (u / p.units_lo) * p.stride_hi + (u % p.units_lo) * p.stride_lo; }
float unit_count() { return float(p.outer) * float(p.inner); }

shared float red[256];
// Sum of `v` over the workgroup's 256 invocations, fixed tree order; result for everyone.
float group_sum(float v) {
  const uint t = gl_LocalInvocationID.x;
  red[t] = v;
  barrier();
  for (uint s = 128u; s > 0u; s >>= 1u) {
    if (t < s) red[t] += red[t + s];
    barrier();
  }
  const float r = red[0];
  barrier();
  return r;
}
#endif
