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
