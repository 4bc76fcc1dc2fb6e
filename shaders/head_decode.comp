#version 450
#extension GL_GOOGLE_include_directive : require
// The regression head's output raw[B, R] -> face parameters, and back. Column j belongs to
// group g (pose, beta, eta, alpha, delta, gamma ...: trainer/objective/head.h) and is decoded as
//   kind 0: out = base[j] + scale[j] raw          kind 1: out = base[j] exp(scale[j] raw)
//   kind 2: out = clamp(base[j] + scale[j] raw, lo, hi)   (the AU intensities alpha: bounded)
// Kind 2's backward is the projected gradient: the clamp's gradient passes where the column is
// inside [lo, hi], and where it is held at a bound it passes only when a descent step would move
// it back inside (a gradient pushing it further out is dropped, so raw does not drift away, and
// one pushing it in still trains it).
// and written group-major into `out`: group g's tensor [B, width_g] starts at offset_g, so
// each group is one contiguous tensor the rendering ops read. mode 0 decodes; mode 1 maps
// the parameters' gradient back to raw (overwrites graw).
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Raw { float raw[]; };
layout(std430, binding = 1) buffer Out { float outp[]; };          // parameters (mode 0) or their gradient (mode 1)
layout(std430, binding = 2) writeonly buffer GRaw { float graw[]; };  // mode 1 only
layout(std430, binding = 3) readonly buffer Col { vec4 col[]; };  // (base, scale, kind, group)
layout(std430, binding = 4) readonly buffer Grp { uvec4 grp[]; };  // (first column, width, offset, -)
layout(push_constant) uniform P { uint B, R, mode; float lo, hi; } p;
void main() {
  const uint i = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (i >= p.B * p.R) return;
  const uint b = i / p.R, j = i % p.R;
  const vec4 cd = col[j];
  const uvec4 g = grp[uint(cd.w)];
  const uint o = g.z + b * g.y + (j - g.x);
  const float r = raw[i];
  const float lin = cd.x + cd.y * r;
  if (p.mode == 0u) {
    outp[o] = cd.z == 1.0 ? cd.x * exp(cd.y * r) : cd.z == 2.0 ? clamp(lin, p.lo, p.hi) : lin;
  } else {
    const float d = outp[o];
    const bool held = cd.z == 2.0 && ((lin < p.lo && d > 0.0) || (lin > p.hi && d < 0.0));
    graw[i] = cd.z == 1.0 ? d * cd.y * cd.x * exp(cd.y * r) : held ? 0.0 : d * cd.y;
  }
}
