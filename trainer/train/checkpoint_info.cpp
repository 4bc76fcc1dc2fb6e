#include "train/checkpoint_info.h"

#include <stdexcept>

#include "error.h"

namespace auface::train {

std::map<std::string, std::string> to_metadata(const CheckpointInfo& info) {
  return {{"run.step", std::to_string(info.step)},
          {"run.stage", info.stage},
          {"run.config_hash", info.config_hash},
          {"run.seed", std::to_string(info.seed)},
          {"arch", info.arch},
          {"run.size", std::to_string(info.size)},
          {"run.norm", nn::norm_name(info.norm)},
          {"run.landmarks", info.landmarks ? "true" : "false"},
          {"run.model", info.model}};
}

CheckpointInfo read_checkpoint_info(const std::map<std::string, std::string>& metadata, const std::string& path) {
  auto required = [&](const std::string& key) -> const std::string& {
    const auto it = metadata.find(key);
    if (it == metadata.end())
      throw InputError(path + ": metadata '" + key + "' is missing (not a checkpoint written by `auface train`)");
    return it->second;
  };
  auto optional = [&](const std::string& key) {
    const auto it = metadata.find(key);
    return it == metadata.end() ? std::string() : it->second;
  };
  auto integer = [&](const std::string& key, const std::string& text) -> int64_t {
    size_t used = 0;
    int64_t v = 0;
    try {
      v = std::stoll(text, &used);
    } catch (const std::logic_error&) { used = 0; }
    if (used == 0 || used != text.size() || v < 0)
      throw InputError(path + ": metadata '" + key + "' is '" + text + "', not a count (a corrupt checkpoint?)");
    return v;
  };
  CheckpointInfo c;
  c.arch = required("arch");
  c.size = integer("run.size", required("run.size"));
  if (c.size <= 0) throw InputError(path + ": metadata 'run.size' is 0 (a corrupt checkpoint?)");
  try {
    c.norm = nn::norm_kind(required("run.norm"));
  } catch (const InputError& e) { throw InputError(path + ": metadata 'run.norm': " + e.what()); }
  c.landmarks = optional("run.landmarks") == "true";
  c.model = optional("run.model");
  c.step = integer("run.step", required("run.step"));
  c.stage = optional("run.stage");
  c.config_hash = optional("run.config_hash");
  if (const std::string s = optional("run.seed"); !s.empty()) {
    size_t used = 0;
    try {
      c.seed = std::stoull(s, &used);
    } catch (const std::logic_error&) { used = 0; }
    if (used == 0 || used != s.size() || s[0] == '-')
      throw InputError(path + ": metadata 'run.seed' is '" + s + "', not a seed (a corrupt checkpoint?)");
  }
  return c;
}

}  // namespace auface::train
