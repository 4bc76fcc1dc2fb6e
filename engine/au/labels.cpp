#include "au/labels.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <map>

#include "error.h"

namespace auface::au {

namespace {

// "AU01_c" -> (1, "_c"), "AU12" -> (12, ""), "4" -> (4, ""); -1 when the name is no AU column.
std::pair<int, std::string> au_column(const std::string& name) {
  std::string t = name;
  if (t.rfind("AU", 0) == 0 || t.rfind("au", 0) == 0) t = t.substr(2);
  size_t digits = 0;
  while (digits < t.size() && std::isdigit(static_cast<unsigned char>(t[digits]))) ++digits;
  if (digits == 0 || digits > 3) return {-1, ""};
  const std::string suffix = t.substr(digits);
  if (!suffix.empty() && suffix != "_c" && suffix != "_p" && suffix != "_r") return {-1, ""};
  return {std::stoi(t.substr(0, digits)), suffix};
}

}  // namespace

AuTable read_au_table(const std::string& path, Role role, const std::string& key, double threshold) {
  const io::CsvTable t = io::read_csv(path);
  AuTable a;
  a.path = path;
  // The key column.
  int kc = -1;
  if (!key.empty()) {
    kc = t.column(key);
    if (kc < 0) throw InputError("'" + path + "' has no key column '" + key + "'");
  } else {
    for (const char* c : {"name", "frame", "image", "file"})
      if ((kc = t.column(c)) >= 0) break;
    if (kc < 0 && au_column(t.header[0]).first <= 0) kc = 0;  // e.g. BP4D's frame column "0"
  }
  a.key_column = kc >= 0 ? t.header[size_t(kc)] : "";  // none: rows are keyed by their line
  // The AU columns, by suffix.
  std::map<std::string, std::map<int, int>> by_suffix;  // suffix -> AU -> column
  for (size_t c = 0; c < t.header.size(); ++c) {
    if (int(c) == kc) continue;
    const auto [au, suffix] = au_column(t.header[c]);
    if (au <= 0) continue;
    // "AU1" and "AU01" (or a column given twice) would be one AU read from two columns.
    if (const auto seen = by_suffix[suffix].find(au); seen != by_suffix[suffix].end())
      throw InputError("'" + path + "' has two columns for AU" + std::to_string(au) + suffix + " ('" +
                       t.header[size_t(seen->second)] + "' and '" + t.header[c] + "'): keep one");
    by_suffix[suffix][au] = int(c);
  }
  std::string suffix;
  if (role == Role::Labels) {
    suffix = by_suffix.count("") ? "" : "_c";
    a.kind = "label";
  } else {
    suffix = by_suffix.count("_c") ? "_c" : (by_suffix.count("_p") ? "_p" : "");
    a.kind = suffix == "_p" ? "probability" : "occurrence";
  }
  if (!by_suffix.count(suffix) || by_suffix[suffix].empty())
    throw InputError("'" + path + "' has no AU columns (expected AU1 / AU01 / 1" +
                     std::string(role == Role::Predictions ? ", AU01_c or AU01_p" : " or AU01_c") + " in the header)");
  std::vector<int> cols;
  for (const auto& [au, c] : by_suffix[suffix]) {
    a.aus.push_back(au);
    cols.push_back(c);
  }
  const int success = role == Role::Predictions ? t.column("success") : -1;
  a.values.reserve(t.rows.size() * a.aus.size());
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    a.keys.push_back(kc >= 0 ? row[size_t(kc)] : std::to_string(t.lines[r]));
    a.lines.push_back(t.lines[r]);
    const bool no_face = success >= 0 && row[size_t(success)] == "0";
    for (size_t k = 0; k < a.aus.size(); ++k) {
      const std::string& cell = row[size_t(cols[k])];
      const std::string col = t.header[size_t(cols[k])];
      int v = kNotCoded;
      if (no_face || cell.empty()) {
        v = kNotCoded;
      } else if (cell == "0" || cell == "1") {
        v = cell == "1";
      } else if (cell == "9" && role == Role::Labels) {
        v = kNotCoded;
      } else {
        size_t used = 0;
        double x = NAN;
        try {
          x = std::stod(cell, &used);
        } catch (const std::exception&) { used = 0; }
        const bool probability = role == Role::Predictions && suffix != "_c";
        if (used == cell.size() && std::isfinite(x) && probability && x >= 0 && x <= 1) {
          v = x > threshold;
        } else if (used == cell.size() && std::isfinite(x) && x == 0) {
          v = 0;  // "0.0"
        } else if (used == cell.size() && std::isfinite(x) && x == 1) {
          v = 1;
        } else {
          throw InputError(
              t.where(r) + ": " + col + " is '" + cell + "' (expected " +
              (role == Role::Labels ? "0, 1, 9 or empty" : (probability ? "a probability in [0, 1]" : "0 or 1")) + ")");
        }
      }
      a.values.push_back(v);
    }
  }
  return a;
}

Match match_from_name(const std::string& s) {
  if (s == "auto") return Match::Auto;
  if (s == "exact") return Match::Exact;
  if (s == "stem") return Match::Stem;
  if (s == "frame") return Match::Frame;
  throw InputError("unknown row matching '" + s + "' (use auto, exact, stem or frame)");
}

const char* match_name(Match m) {
  switch (m) {
    case Match::Auto: return "auto";
    case Match::Exact: return "exact";
    case Match::Stem: return "stem";
    case Match::Frame: return "frame";
  }
  return "?";
}

std::string match_key(const std::string& key, Match m) {
  if (m == Match::Stem) {
    std::string k = key;
    const size_t hash = k.rfind('#');
    const std::string frame = hash == std::string::npos ? "" : k.substr(hash);
    if (hash != std::string::npos) k = k.substr(0, hash);
    return std::filesystem::path(k).stem().string() + frame;
  }
  if (m == Match::Frame) {
    size_t e = key.size();
    while (e > 0 && !std::isdigit(static_cast<unsigned char>(key[e - 1]))) --e;
    size_t b = e;
    while (b > 0 && std::isdigit(static_cast<unsigned char>(key[b - 1]))) --b;
    if (b == e) return "";
    const std::string digits = key.substr(b, e - b);
    const size_t nz = digits.find_first_not_of('0');
    return nz == std::string::npos ? "0" : digits.substr(nz);
  }
  return key;
}

Evaluation evaluate(const AuTable& pred, const AuTable& lab, Match m, const std::vector<int32_t>& wanted,
                    const std::vector<size_t>& label_rows) {
  Evaluation e;
  if (wanted.empty()) {
    std::set_intersection(pred.aus.begin(), pred.aus.end(), lab.aus.begin(), lab.aus.end(), std::back_inserter(e.aus));
    if (e.aus.empty())
      throw InputError("'" + pred.path + "' and '" + lab.path + "' share no AU (predictions have " +
                       std::to_string(pred.aus.size()) + " AU columns, labels " + std::to_string(lab.aus.size()) + ")");
  } else {
    e.aus = wanted;
    for (int32_t au : wanted)
      for (const AuTable* t : {&pred, &lab})
        if (std::find(t->aus.begin(), t->aus.end(), au) == t->aus.end())
          throw InputError("'" + t->path + "' has no column for AU" + std::to_string(au));
  }
  auto column = [](const AuTable& t, int32_t au) {
    return size_t(std::find(t.aus.begin(), t.aus.end(), au) - t.aus.begin());
  };
  std::vector<size_t> rows = label_rows;
  if (rows.empty())
    for (size_t r = 0; r < lab.keys.size(); ++r) rows.push_back(r);
  // Pair prediction rows with label rows under one matching rule.
  auto pair_up = [&](Match rule, std::vector<std::pair<size_t, size_t>>& pairs) {
    std::map<std::string, size_t> index;
    for (size_t r : rows) {
      const std::string k = match_key(lab.keys[r], rule);
      if (k.empty()) continue;
      if (!index.emplace(k, r).second)
        throw InputError("'" + lab.path + "' line " + std::to_string(lab.lines[r]) + ": the row key '" + lab.keys[r] +
                         "' repeats under " + match_name(rule) +
                         " matching (another label row has it); use --match exact or a "
                         "key column that names each row once");
    }
    pairs.clear();
    for (size_t p = 0; p < pred.keys.size(); ++p) {
      const auto it = index.find(match_key(pred.keys[p], rule));
      if (it != index.end()) pairs.push_back({p, it->second});
    }
  };
  std::vector<std::pair<size_t, size_t>> pairs;
  if (m == Match::Auto) {
    for (Match rule : {Match::Exact, Match::Stem, Match::Frame}) {
      pair_up(rule, pairs);
      e.match = rule;
      if (!pairs.empty()) break;
    }
  } else {
    pair_up(m, pairs);
    e.match = m;
  }
  const size_t K = e.aus.size();
  std::vector<int> p(pairs.size() * K);
  std::vector<float> z(pairs.size() * K);
  std::vector<size_t> pc(K), lc(K);
  for (size_t k = 0; k < K; ++k) {
    pc[k] = column(pred, e.aus[k]);
    lc[k] = column(lab, e.aus[k]);
  }
  std::vector<char> label_used(lab.keys.size(), 0);
  for (size_t i = 0; i < pairs.size(); ++i) {
    const auto [pr, lr] = pairs[i];
    label_used[lr] = 1;
    bool any = false;
    for (size_t k = 0; k < K; ++k) {
      const int v = pred.value(pr, pc[k]);
      any |= v != kNotCoded;
      p[i * K + k] = v == 1;
      const int l = lab.value(lr, lc[k]);
      // No prediction for this AU (a frame without a face): excluded like an uncoded label.
      z[i * K + k] = v == kNotCoded ? float(kNotCoded) : float(l);
    }
    if (!any) ++e.no_prediction;
  }
  e.matched = int64_t(pairs.size());
  e.unmatched_predictions = int64_t(pred.keys.size()) - e.matched;
  for (size_t r : rows) e.unmatched_labels += !label_used[r];
  e.scores = pairs.empty() ? std::vector<AuScore>(K) : score(p, z, int64_t(K));
  e.mean_f1 = average_f1(e.scores);
  return e;
}

}  // namespace auface::au
