// Shared by project*.comp: pose layout and the rotation. Mirrored by ops/project.cpp.
// pose[b] = (pitch, yaw, roll, s, tx, ty), angles in radians, s in pixels per model unit.
// R = Rz(roll) Rx(pitch) Ry(yaw): yaw turns the head left/right about y, pitch nods about x,
// roll tilts about z. The only singular pose is pitch = +-90 deg (chin up/down), far outside
// what faces do; yaw up to +-90 deg (profiles) is regular.
// The head turns about a fixed model point c (the model's centre, e.g. the landmarks'
// centroid on the mean face), so (tx, ty) is where c lands in the image and a yaw does not
// drag the face sideways (rotating about a far-away origin couples yaw with tx and makes
// fitting slow). With P = R (S - c):
// image space: u = s P_x + tx, v = ty - s P_y (pixels, y down), depth z = s P_z (larger is
// nearer the camera).
// The camera per image, camera[b] = (kappa, px, py): kappa = 1 / f (f the focal length in
// pixels), (px, py) the principal point. kappa = 0 is the weak perspective above (Eq. 11),
// bit for bit. Otherwise a pinhole whose optical centre sits f / s model units in front of c
// (so s is still the scale at c's depth and (tx, ty) still where c lands): with m = s P_z,
//   rho = 1 / (1 - kappa m),  u = px + rho (s P_x + tx - px),  v = py + rho (ty - s P_y - py),
//   z = rho m   (affine in the inverse distance, so it interpolates linearly on screen).
// 1 - kappa m is clamped at kMinDepthRatio (a point nearer the camera than a tenth of the face
// centre's distance: no face is; the clamp only keeps a wild optimiser step finite).
layout(push_constant) uniform ProjectPush {
  uint B;
  uint V;
  float cx, cy, cz;
} p;

mat3 from_rows(vec3 r0, vec3 r1, vec3 r2) { return transpose(mat3(r0, r1, r2)); }
mat3 rot_x(float a) { float c = cos(a), s = sin(a); return from_rows(vec3(1, 0, 0), vec3(0, c, -s), vec3(0, s, c)); }
mat3 rot_y(float a) { float c = cos(a), s = sin(a); return from_rows(vec3(c, 0, s), vec3(0, 1, 0), vec3(-s, 0, c)); }
mat3 rot_z(float a) { float c = cos(a), s = sin(a); return from_rows(vec3(c, -s, 0), vec3(s, c, 0), vec3(0, 0, 1)); }
mat3 drot_x(float a) { float c = cos(a), s = sin(a); return from_rows(vec3(0), vec3(0, -s, -c), vec3(0, c, -s)); }
mat3 drot_y(float a) { float c = cos(a), s = sin(a); return from_rows(vec3(-s, 0, c), vec3(0), vec3(-c, 0, -s)); }
mat3 drot_z(float a) { float c = cos(a), s = sin(a); return from_rows(vec3(-s, -c, 0), vec3(c, -s, 0), vec3(0)); }
mat3 rotation(float pitch, float yaw, float roll) { return rot_z(roll) * rot_x(pitch) * rot_y(yaw); }
const float kMinDepthRatio = 0.1;
// The projection of a rotated point r = R (S - c) for scale s, translation t and camera cam.
vec3 project_point(vec3 r, float s, vec2 t, vec3 cam) {
  const float m = s * r.z, rho = 1.0 / max(1.0 - cam.x * m, kMinDepthRatio), e = rho - 1.0;
  const float wu = s * r.x + t.x, wv = t.y - s * r.y;
  return vec3(wu + e * (wu - cam.y), wv + e * (wv - cam.z), rho * m);
}
// dL/d(weak-perspective X) from dL/dX = g: the perspective factor's chain rule, so the weak
// perspective's backward (project_bwd_*.comp) applies unchanged. Identity for kappa = 0.
vec3 weak_gradient(vec3 r, float s, vec2 t, vec3 cam, vec3 g) {
  if (cam.x == 0.0) return g;
  const float m = s * r.z, d = 1.0 - cam.x * m, rho = 1.0 / max(d, kMinDepthRatio);
  const float a = s * r.x + t.x - cam.y, b = t.y - s * r.y - cam.z;
  const float gm = d > kMinDepthRatio ? rho * rho * (cam.x * (g.x * a + g.y * b) + g.z) : rho * g.z;
  return vec3(rho * g.x, rho * g.y, gm);
}
