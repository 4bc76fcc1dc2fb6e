#include "au/prior.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "au/labels.h"
#include "error.h"
#include "io/atomic_file.h"

namespace auface::au {

const std::vector<int>& bn_aus() {
  static const std::vector<int> a = {1, 2, 4, 6, 7, 12, 15, 17};
  return a;
}

const std::vector<std::pair<int, int>>& c2_pairs() {
  static const std::vector<std::pair<int, int>> c = {{1, 2}, {4, 7}, {6, 12},  {15, 17},
                                                     {2, 6}, {2, 7}, {12, 15}, {12, 17}};
  return c;
}

bool positively_correlated(int i, int j) {
  static const std::vector<std::pair<int, int>> pos = {{1, 2},  {4, 7},   {4, 9},   {7, 9},   {6, 12},
                                                       {9, 17}, {15, 17}, {15, 24}, {17, 24}, {23, 24}};
  for (auto [a, b] : pos)
    if ((a == i && b == j) || (a == j && b == i)) return true;
  return false;
}

double PairTable::cond(int zi, int zj) const { return p[zi][zj] / (p[0][zj] + p[1][zj]); }

const PairTable& Prior::pair(int i, int j) const {
  for (const auto& t : pairs)
    if (t.i == i && t.j == j) return t;
  throw Error("the AU prior has no table for the pair (" + std::to_string(i) + ", " + std::to_string(j) + ")");
}

namespace {

int index_of(int au) {
  const auto& a = bn_aus();
  return static_cast<int>(std::find(a.begin(), a.end(), au) - a.begin());
}
int bit(int state, int au) { return (state >> index_of(au)) & 1; }

// The network: a DAG over the 8 AUs with one edge per pair of C2 (each constrained pair is a
// parent-child pair, so its dependence is represented directly): brows 1 -> 2; 2 -> 6, 2 -> 7
// (the outer brow raise rarely comes with cheek raise or lid tightening); 4 -> 7 (brow lowerer
// with lid tightener); 6 -> 12 (Duchenne smile); 12 -> 15, 12 -> 17 (a smile excludes lip
// corner depression and chin raise); 15 -> 17 (they co-occur).
const std::vector<std::pair<int, std::vector<int>>>& structure() {
  static const std::vector<std::pair<int, std::vector<int>>> s = {{1, {}},     {4, {}},   {2, {1}},   {6, {2}},
                                                                  {7, {2, 4}}, {12, {6}}, {15, {12}}, {17, {12, 15}}};
  return s;
}

std::vector<PairTable> pair_tables(const std::vector<double>& joint) {
  std::vector<PairTable> out;
  for (auto [i, j] : c2_pairs()) {
    PairTable t;
    t.i = i;
    t.j = j;
    for (int s = 0; s < 256; ++s) t.p[bit(s, i)][bit(s, j)] += joint[s];
    out.push_back(t);
  }
  return out;
}

void check_constraints(const std::vector<PairTable>& tables, double margin_used, const std::string& what) {
  for (const auto& t : tables) {
    double sum = t.p[0][0] + t.p[0][1] + t.p[1][0] + t.p[1][1];
    if (std::abs(sum - 1.0) > 1e-9)
      throw Error(what + ": table (" + std::to_string(t.i) + "," + std::to_string(t.j) + ") does not sum to 1");
    const bool pos = positively_correlated(t.i, t.j);
    // Table 1 / Eq. 9, both directions.
    for (int dir = 0; dir < 2; ++dir) {
      const double c1 = dir == 0 ? t.cond(1, 1) : t.p[1][1] / (t.p[1][0] + t.p[1][1]);
      const bool ok = pos ? c1 > 0.5 + 0.5 * margin_used : c1 < 0.5 - 0.5 * margin_used;
      if (!ok)
        throw Error(what + ": the " + std::string(pos ? "positive" : "negative") + " pair (" + std::to_string(t.i) +
                    ", " + std::to_string(t.j) + ") violates Table 1 (conditional " + std::to_string(c1) + ")");
    }
  }
}

}  // namespace

Prior build_prior(const BuildOptions& o) {
  if (!(o.margin > 0 && o.margin < 0.5)) throw InputError("prior margin must be in (0, 0.5)");
  // Constraint features f_c(x) with E[f_c] >= 0: for positive (i, j), given j: z_i z_j - (0.5 + m) z_j;
  // for negative: (0.5 - m) z_j - z_i z_j. Both directions of every pair.
  std::vector<std::array<double, 256>> f;
  for (auto [i, j] : c2_pairs())
    for (int dir = 0; dir < 2; ++dir) {
      const int a = dir == 0 ? i : j, b = dir == 0 ? j : i;
      std::array<double, 256> fc{};
      for (int s = 0; s < 256; ++s) {
        const double za = bit(s, a), zb = bit(s, b);
        fc[s] = positively_correlated(i, j) ? za * zb - (0.5 + o.margin) * zb : (0.5 - o.margin) * zb - za * zb;
      }
      f.push_back(fc);
    }
  // Maximum entropy subject to E[f_c] >= 0: p(x) ~ exp(sum_c l_c f_c(x)), l >= 0 minimising
  // log Z (the dual), by projected gradient descent (the gradient is -E[f_c]).
  std::vector<double> lambda(f.size(), 0.0), joint(256);
  for (int it = 0; it < 20000; ++it) {
    double z = 0;
    for (int s = 0; s < 256; ++s) {
      double e = 0;
      for (size_t c = 0; c < f.size(); ++c) e += lambda[c] * f[c][s];
      joint[s] = std::exp(e);
      z += joint[s];
    }
    double worst = 0;
    for (int s = 0; s < 256; ++s) joint[s] /= z;
    for (size_t c = 0; c < f.size(); ++c) {
      double ef = 0;
      for (int s = 0; s < 256; ++s) ef += joint[s] * f[c][s];
      lambda[c] = std::max(0.0, lambda[c] - 2.0 * ef);
      if (lambda[c] > 0 || ef < 0) worst = std::max(worst, std::abs(ef));
    }
    if (worst < 1e-10) break;
  }
  // The network's conditionals from the joint; its own joint by exact enumeration.
  nlohmann::json cpts = nlohmann::json::array();
  std::vector<double> bn(256, 1.0);
  for (const auto& [node, parents] : structure()) {
    const int np = static_cast<int>(parents.size());
    std::vector<double> p1(size_t(1) << np);
    nlohmann::json rows = nlohmann::json::array();
    for (int cfg = 0; cfg < (1 << np); ++cfg) {
      double num = 0, den = 0;
      for (int s = 0; s < 256; ++s) {
        bool match = true;
        for (int k = 0; k < np; ++k) match = match && bit(s, parents[k]) == ((cfg >> k) & 1);
        if (!match) continue;
        den += joint[s];
        if (bit(s, node)) num += joint[s];
      }
      p1[cfg] = num / den;
      rows.push_back({{"parents", cfg}, {"p1", p1[cfg]}});
    }
    cpts.push_back({{"au", node}, {"parents", parents}, {"table", rows}});
    for (int s = 0; s < 256; ++s) {
      int cfg = 0;
      for (int k = 0; k < np; ++k) cfg |= bit(s, parents[k]) << k;
      bn[s] *= bit(s, node) ? p1[cfg] : 1.0 - p1[cfg];
    }
  }
  Prior pr;
  pr.pairs = pair_tables(bn);
  pr.source = "auface prior build: data-free, maximum-entropy joint under Table 1 (margin " + std::to_string(o.margin) +
              ", both directions of each pair), Bayesian network conditionals from it (docs/au.md)";
  pr.extra = {{"kind", "bayesian-network"}, {"aus", bn_aus()}, {"margin", o.margin}, {"cpts", cpts}};
  check_constraints(pr.pairs, o.margin * 0.5, "data-free prior");
  return pr;
}

Prior prior_from_labels(const std::vector<std::string>& files, double smoothing) {
  if (files.empty()) throw InputError("prior from-labels: no label files");
  std::map<std::pair<int, int>, std::array<std::array<double, 2>, 2>> counts;
  for (auto [i, j] : c2_pairs()) counts[{i, j}] = {{{smoothing, smoothing}, {smoothing, smoothing}}};
  int64_t rows_read = 0;
  for (const auto& file : files) {
    const AuTable t = read_au_table(file, Role::Labels);
    std::map<int, size_t> col;  // AU -> column of t
    for (size_t k = 0; k < t.aus.size(); ++k) col[t.aus[k]] = k;
    for (int au : bn_aus())
      if (!col.count(au))
        throw InputError("'" + file + "' has no column for AU" + std::to_string(au) +
                         " (columns AU1 / AU01 / 1 expected)");
    for (size_t r = 0; r < t.keys.size(); ++r) {
      ++rows_read;
      for (auto [i, j] : c2_pairs()) {
        const int zi = t.value(r, col[i]), zj = t.value(r, col[j]);
        if (zi != kNotCoded && zj != kNotCoded) counts[{i, j}][zi][zj] += 1;
      }
    }
  }
  Prior pr;
  nlohmann::json raw = nlohmann::json::array();
  for (auto [i, j] : c2_pairs()) {
    const auto& c = counts[{i, j}];
    const double total = c[0][0] + c[0][1] + c[1][0] + c[1][1];
    PairTable t;
    t.i = i;
    t.j = j;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        t.p[a][b] = c[a][b] / total;
        // The prior's reader takes only entries in (0, 1): an empty cell (two AUs never seen
        // in that combination, with no smoothing) would make a file that `fit --prior` refuses.
        if (!(t.p[a][b] > 0 && t.p[a][b] < 1))
          throw InputError("prior from-labels: AU" + std::to_string(i) + " " + (a ? "present" : "absent") + " with AU" +
                           std::to_string(j) + " " + (b ? "present" : "absent") + " has " +
                           (total > 0 ? "a share of " + std::to_string(t.p[a][b]) : std::string("no coded rows")) +
                           " in the labels: give --smoothing > 0 (Laplace counts) or more varied labels");
      }
    pr.pairs.push_back(t);
    raw.push_back({{"i", i}, {"j", j}, {"counts", c}});
  }
  pr.source = "auface prior from-labels: " + std::to_string(rows_read) + " rows from " + std::to_string(files.size()) +
              " file(s), Laplace smoothing " + std::to_string(smoothing);
  pr.extra = {{"kind", "label-counts"}, {"files", files}, {"counts", raw}};
  return pr;
}

nlohmann::json prior_to_json(const Prior& p) {
  nlohmann::json pairs = nlohmann::json::array();
  for (const auto& t : p.pairs)
    pairs.push_back({{"i", t.i},
                     {"j", t.j},
                     {"table", {{t.p[0][0], t.p[0][1]}, {t.p[1][0], t.p[1][1]}}},
                     {"relation", positively_correlated(t.i, t.j) ? "positive" : "negative"}});
  return {{"format", "auface-au-prior"},
          {"format_version", 1},
          {"source", p.source},
          {"table_layout", "table[z_i][z_j] = p_prior(z_i, z_j)"},
          {"pairs", pairs},
          {"model", p.extra}};
}

Prior prior_from_json(const nlohmann::json& j, const std::string& what) {
  if (!j.is_object() || j.value("format", "") != "auface-au-prior")
    throw InputError(what +
                     " is not an auface AU prior (format 'auface-au-prior'); make one with 'auface prior build'");
  Prior p;
  p.source = j.value("source", "");
  p.extra = j.value("model", nlohmann::json::object());
  for (const auto& e : j.at("pairs")) {
    PairTable t;
    t.i = e.at("i").get<int>();
    t.j = e.at("j").get<int>();
    double s = 0;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        t.p[a][b] = e.at("table").at(a).at(b).get<double>();
        if (!(t.p[a][b] > 0 && t.p[a][b] < 1)) throw InputError(what + ": table entries must be in (0, 1)");
        s += t.p[a][b];
      }
    if (std::abs(s - 1) > 1e-6)
      throw InputError(what + ": the table of (" + std::to_string(t.i) + ", " + std::to_string(t.j) +
                       ") does not sum to 1");
    p.pairs.push_back(t);
  }
  return p;
}

void save_prior(const Prior& p, const std::string& path) {
  io::write_atomically(path, [&](std::ostream& out) { out << prior_to_json(p).dump(2) << "\n"; });
}

Prior load_prior(const std::string& path) {
  const std::string text = io::read_text_file(path, io::kMaxSmallText, "AU prior");
  try {
    return prior_from_json(nlohmann::json::parse(text), "'" + path + "'");
  } catch (const nlohmann::json::exception& e) {
    throw InputError("'" + path + "' is not a valid AU prior: " + e.what());
  }
}

std::vector<ops::CorrPair> corr_pairs(const Prior& prior, const std::vector<int32_t>& au_ids) {
  std::vector<ops::CorrPair> out;
  auto index = [&](int au) -> int64_t {
    for (size_t k = 0; k < au_ids.size(); ++k)
      if (au_ids[k] == au) return static_cast<int64_t>(k);
    return -1;
  };
  for (const auto& t : prior.pairs) {
    const int64_t ki = index(t.i), kj = index(t.j);
    if (ki < 0 || kj < 0) continue;  // the model lacks one of the AUs
    const double pj1 = t.p[0][1] + t.p[1][1], pj0 = t.p[0][0] + t.p[1][0];
    const double pi1 = t.p[1][0] + t.p[1][1], pi0 = t.p[0][0] + t.p[0][1];
    out.push_back({ki, kj, t.p[1][1] / pj1, t.p[1][0] / pj0, t.p[1][1] / pi1, t.p[0][1] / pi0});
  }
  return out;
}

}  // namespace auface::au
