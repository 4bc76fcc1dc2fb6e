#include "model/device_model.h"

#include "vk/context.h"

namespace auface::model {

namespace {

template <class T>
uint64_t padded_bytes(const std::vector<T>& v) {
  return (std::max<uint64_t>(4, v.size() * sizeof(T)) + 255) & ~uint64_t(255);
}

}  // namespace

std::vector<float> pad_vertex_rows(const std::vector<float>& src, int64_t modes, int64_t V, int64_t width,
                                   const std::vector<uint32_t>& rows) {
  const int64_t n = rows.empty() ? V : int64_t(rows.size()), np = padded_vertices(n);
  std::vector<float> out(size_t(modes * np * width), 0.0f);
  for (int64_t q = 0; q < modes; ++q)
    for (int64_t i = 0; i < n; ++i) {
      const int64_t v = rows.empty() ? i : int64_t(rows[size_t(i)]);
      for (int64_t c = 0; c < width; ++c) out[size_t((q * np + i) * width + c)] = src[size_t((q * V + v) * width + c)];
    }
  return out;
}

std::vector<float> channel_shared_fields(const std::vector<float>& basis, int64_t A, int64_t V) {
  if (A <= 0 || A % 3 != 0 || basis.size() != size_t(A * V * 3)) return {};
  std::vector<float> fields(size_t(A / 3 * V));
  for (int64_t f = 0; f < A / 3; ++f)
    for (int64_t v = 0; v < V; ++v) {
      const float e = basis[size_t(((3 * f) * V + v) * 3)];
      for (int64_t ch = 0; ch < 3; ++ch)
        for (int64_t c = 0; c < 3; ++c)
          if (basis[size_t(((3 * f + ch) * V + v) * 3 + c)] != (c == ch ? e : 0.0f)) return {};
      fields[size_t(f * V + v)] = e;
    }
  return fields;
}

DeviceModel upload_model(vk::Context& ctx, const FaceModel& m) {
  m.validate("model '" + m.name + "' for upload");
  DeviceModel d;
  d.V = m.vertices;
  d.Vp = padded_vertices(d.V);
  d.N = m.identity_modes();
  d.M = m.expression_shapes();
  d.K = m.au_count();
  d.T = m.triangle_count();
  d.A = m.albedo_modes();
  const auto id_basis = pad_vertex_rows(m.id_basis, d.N, d.V, 3), exp_basis = pad_vertex_rows(m.exp_basis, d.M, d.V, 3),
             au_masks = pad_vertex_rows(m.au_masks, d.K, d.V, 1);
  // A basis of per-channel copies of scalar fields (ICT's Laplacian eigenbasis) is stored as
  // those fields: the shading reads a ninth of the bytes (ops/shade.h).
  const std::vector<float> fields = channel_shared_fields(m.albedo_basis, d.A, d.V);
  const auto albedo_basis =
      fields.empty() ? pad_vertex_rows(m.albedo_basis, d.A, d.V, 3) : pad_vertex_rows(fields, d.A / 3, d.V, 1);
  const uint64_t bytes = padded_bytes(m.mean) + padded_bytes(id_basis) + padded_bytes(m.id_sigma) +
                         padded_bytes(exp_basis) + padded_bytes(au_masks) + padded_bytes(m.au_templates) +
                         padded_bytes(m.au_template_weights) + padded_bytes(m.template_neutral) +
                         padded_bytes(m.triangles) + padded_bytes(m.landmarks) + padded_bytes(m.face_region) +
                         padded_bytes(m.albedo_mean) + padded_bytes(albedo_basis);
  d.arena = std::make_unique<vk::Arena>(ctx, bytes, "face model '" + m.name + "'");
  auto put = [&](const auto& data, Shape shape, const std::string& name) {
    using T = typename std::decay_t<decltype(data)>::value_type;
    Tensor t = Tensor::empty(*d.arena, std::move(shape), dtype_of<T>(), name);
    t.upload(std::span<const T>(data));
    return t;
  };
  d.mean = put(m.mean, {d.V, 3}, "mean");
  d.id_basis = put(id_basis, {d.N, d.Vp, 3}, "identity basis");
  d.id_sigma = put(m.id_sigma, {d.N}, "identity sigma");
  d.exp_basis = put(exp_basis, {d.M, d.Vp, 3}, "expression basis");
  d.au_masks = put(au_masks, {d.K, d.Vp}, "AU masks");
  d.au_templates = put(m.au_templates, {d.K, d.V, 3}, "AU templates");
  d.au_template_weights = put(m.au_template_weights, {d.K, d.M}, "AU template weights");
  d.template_neutral = put(m.template_neutral, {d.K ? d.V : 0, 3}, "template neutral");
  d.triangles = put(m.triangles, {d.T, 3}, "triangles");
  d.landmarks = put(m.landmarks, {int64_t(m.landmarks.size())}, "landmarks");
  d.face_region = put(m.face_region, {int64_t(m.face_region.size())}, "face region");
  d.albedo_mean = put(m.albedo_mean, {d.V, 3}, "albedo mean");
  d.albedo_basis = fields.empty() ? put(albedo_basis, {d.A, d.Vp, 3}, "albedo basis")
                                  : put(albedo_basis, {d.A / 3, d.Vp}, "albedo basis (per channel)");
  return d;
}

DeviceModel share_device_model(const DeviceModel& d) {
  DeviceModel s;
  s.V = d.V, s.Vp = d.Vp, s.N = d.N, s.M = d.M, s.K = d.K, s.T = d.T, s.A = d.A;
  s.mean = d.mean, s.id_basis = d.id_basis, s.id_sigma = d.id_sigma, s.exp_basis = d.exp_basis;
  s.au_masks = d.au_masks, s.au_templates = d.au_templates, s.au_template_weights = d.au_template_weights;
  s.template_neutral = d.template_neutral, s.triangles = d.triangles, s.landmarks = d.landmarks;
  s.face_region = d.face_region, s.albedo_mean = d.albedo_mean, s.albedo_basis = d.albedo_basis;
  return s;
}

}  // namespace auface::model
