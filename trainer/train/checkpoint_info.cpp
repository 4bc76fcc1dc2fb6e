#include "train/checkpoint_info.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>

#include "error.h"

namespace auface::train {

namespace {

// text read whole by parse (a std::sto* call), or nothing when it is not one number.
template <class T, class Parse>
std::optional<T> whole(const std::string& text, Parse parse) {
  size_t used = 0;
  T v{};
  try {
    v = parse(text, &used);
  } catch (const std::logic_error&) { return std::nullopt; }
  if (used == 0 || used != text.size()) return std::nullopt;
  return v;
}

// A float as text that reads back to the same float ("inf" for no bound).
std::string number_text(float v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", double(v));
  return b;
}

}  // namespace

std::map<std::string, std::string> to_metadata(const CheckpointInfo& info) {
  return {{"run.step", std::to_string(info.step)},
          {"run.stage", info.stage},
          {"run.config_hash", info.config_hash},
          {"run.seed", std::to_string(info.seed)},
          {"arch", info.arch},
          {"run.size", std::to_string(info.size)},
          {"run.norm", nn::norm_name(info.norm)},
          {"run.landmarks", info.landmarks ? "true" : "false"},
          {"run.model", info.model},
          {"run.alpha_min", number_text(info.alpha.lower)},
          {"run.alpha_max", number_text(info.alpha.upper)}};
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
  auto malformed = [&](const std::string& key, const std::string& text, const char* what) {
    return InputError(path + ": metadata '" + key + "' is '" + text + "', not " + what + " (a corrupt checkpoint?)");
  };
  auto integer = [&](const std::string& key, const std::string& text) {
    const auto v = whole<int64_t>(text, [](const std::string& t, size_t* u) { return std::stoll(t, u); });
    if (!v || *v < 0) throw malformed(key, text, "a count");
    return *v;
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
    const auto v = whole<uint64_t>(s, [](const std::string& t, size_t* u) { return std::stoull(t, u); });
    if (!v || s[0] == '-') throw malformed("run.seed", s, "a seed");
    c.seed = *v;
  }
  const std::string lo = optional("run.alpha_min"), hi = optional("run.alpha_max");
  c.alpha_recorded = !lo.empty() && !hi.empty();
  if (c.alpha_recorded) {
    auto number = [&](const std::string& key, const std::string& text) {
      const auto v = whole<float>(text, [](const std::string& t, size_t* u) { return std::stof(t, u); });
      if (!v || std::isnan(*v)) throw malformed(key, text, "a number");
      return *v;
    };
    c.alpha.lower = number("run.alpha_min", lo);
    c.alpha.upper = number("run.alpha_max", hi);
    if (!std::isfinite(c.alpha.lower) || !(c.alpha.upper > c.alpha.lower))
      throw InputError(path + ": metadata 'run.alpha_min' / 'run.alpha_max' are not a range (a corrupt checkpoint?)");
  }
  return c;
}

}  // namespace auface::train
