// Spherical-harmonics Lambertian shading, K = 3 bands (9 coefficients per colour channel).
// Basis order k = (l, m): 0 (0,0); 1 (1,-1); 2 (1,0); 3 (1,1); 4 (2,-2); 5 (2,-1); 6 (2,0);
// 7 (2,1); 8 (2,2). H_k(n) = A_l Y_k(n): the real orthonormal SH Y_k times the Lambertian
// kernel's band factors A_0 = pi, A_1 = 2 pi / 3, A_2 = pi / 4 (Ramamoorthi and Hanrahan 2001),
// so gamma are the SH coefficients of the incident radiance and
// irradiance(n) = sum_k gamma_k H_k(n). gamma = (1 / (pi Y_0), 0, ..., 0) is uniform white
// light of irradiance 1. Mirrored by ops/shade.cpp (ref::sh_basis).
const float SH_Y0 = 0.28209479177387814, SH_Y1 = 0.4886025119029199, SH_Y2A = 1.0925484305920792,
            SH_Y20 = 0.31539156525252005, SH_Y22 = 0.5462742152960396;
const float SH_A0 = 3.14159265358979, SH_A1 = 2.09439510239319, SH_A2 = 0.785398163397448;

void sh_basis(vec3 n, out float H[9]) {
  H[0] = SH_A0 * SH_Y0;
  H[1] = SH_A1 * SH_Y1 * n.y;
  H[2] = SH_A1 * SH_Y1 * n.z;
  H[3] = SH_A1 * SH_Y1 * n.x;
  H[4] = SH_A2 * SH_Y2A * n.x * n.y;
  H[5] = SH_A2 * SH_Y2A * n.y * n.z;
  H[6] = SH_A2 * SH_Y20 * (3.0 * n.z * n.z - 1.0);
  H[7] = SH_A2 * SH_Y2A * n.x * n.z;
  H[8] = SH_A2 * SH_Y22 * (n.x * n.x - n.y * n.y);
}

// d(sum_k g_k H_k(n)) / dn for coefficients g.
vec3 sh_grad(vec3 n, float g[9]) {
  vec3 d = vec3(0.0);
  d.y += SH_A1 * SH_Y1 * g[1];
  d.z += SH_A1 * SH_Y1 * g[2];
  d.x += SH_A1 * SH_Y1 * g[3];
  d += SH_A2 * SH_Y2A * g[4] * vec3(n.y, n.x, 0.0);
  d += SH_A2 * SH_Y2A * g[5] * vec3(0.0, n.z, n.y);
  d += SH_A2 * SH_Y20 * g[6] * vec3(0.0, 0.0, 6.0 * n.z);
  d += SH_A2 * SH_Y2A * g[7] * vec3(n.z, 0.0, n.x);
  d += SH_A2 * SH_Y22 * g[8] * vec3(2.0 * n.x, -2.0 * n.y, 0.0);
  return d;
}

layout(push_constant) uniform ShadePush {
  uint B;
  uint V;
  uint A;       // albedo modes
  uint per_channel;  // 1: the basis is given per channel (below)
} p;

// The albedo basis on the device is [A, Vp, 3] in the padded layout (vertex_block.glsl), or,
// with p.per_channel = 1, [A / 3, Vp]: mode 3f + ch is field f in channel ch alone (the same scalar
// field for the three channels, as for a Laplacian eigenbasis): a ninth of the bytes.
#include "vertex_block.glsl"
