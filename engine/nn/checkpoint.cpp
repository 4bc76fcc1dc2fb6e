#include "nn/checkpoint.h"

namespace auface::nn {

void save_checkpoint(const std::string& path, const ResNet& net, const AdamW* opt,
                     const std::map<std::string, std::string>& extra) {
  io::SafeTensors st = net.state_dict();
  for (const auto& [k, v] : extra) st.metadata[k] = v;
  if (opt) {
    const auto m = opt->m().download<float>(), v = opt->v().download<float>();
    for (const auto& p : net.params()) {
      const int64_t n = shape_numel(p.shape);
      st.tensors["optim.exp_avg." + p.name] =
          io::st_f32(std::vector<float>(m.begin() + p.offset, m.begin() + p.offset + n), p.shape);
      st.tensors["optim.exp_avg_sq." + p.name] =
          io::st_f32(std::vector<float>(v.begin() + p.offset, v.begin() + p.offset + n), p.shape);
    }
    const OptimStatus s = opt->status();
    st.metadata["optim.step"] = std::to_string(s.step);
    st.metadata["optim.skipped"] = std::to_string(s.skipped);
    st.metadata["optim.clipped"] = std::to_string(s.clipped);
    char lr[32];
    std::snprintf(lr, sizeof lr, "%.9g", double(s.lr));
    st.metadata["optim.lr"] = lr;
  }
  io::write_safetensors(path, st);
}

std::map<std::string, std::string> load_checkpoint(const std::string& path, ResNet& net, AdamW* opt) {
  const io::SafeTensors st = io::read_safetensors(path);
  auto meta = [&](const std::string& k) -> std::string {
    auto it = st.metadata.find(k);
    if (it == st.metadata.end())
      throw InputError(path + ": metadata '" + k + "' is missing (not a training checkpoint?)");
    return it->second;
  };
  auto it = st.metadata.find("arch");
  if (it != st.metadata.end() && it->second != net.config().arch)
    throw InputError(path + ": a checkpoint of " + it->second + ", the network is " + net.config().arch);
  // Check and gather everything before changing anything.
  std::vector<float> m, v;
  uint32_t step = 0, skipped = 0, clipped = 0;
  float lr = 0;
  if (opt) {
    m.assign(size_t(opt->size()), 0.0f);
    v.assign(size_t(opt->size()), 0.0f);
    for (const auto& p : net.params()) {
      const auto a = st.f32("optim.exp_avg." + p.name, p.shape), b = st.f32("optim.exp_avg_sq." + p.name, p.shape);
      std::copy(a.begin(), a.end(), m.begin() + p.offset);
      std::copy(b.begin(), b.end(), v.begin() + p.offset);
    }
    try {
      step = uint32_t(std::stoul(meta("optim.step")));
      skipped = uint32_t(std::stoul(meta("optim.skipped")));
      clipped = uint32_t(std::stoul(meta("optim.clipped")));
      lr = std::stof(meta("optim.lr"));
    } catch (const std::logic_error&) {
      throw InputError(path + ": optimizer counters in the metadata are not numbers");
    }
  }
  net.load_state_dict(st);  // checks every network tensor before it changes any
  if (opt) {
    Tensor tm = opt->m(), tv = opt->v();  // handles sharing the optimizer's storage
    tm.upload(m);
    tv.upload(v);
    opt->set_counters(step, skipped, clipped);
    opt->set_lr(lr);
  }
  return st.metadata;
}

}  // namespace auface::nn
