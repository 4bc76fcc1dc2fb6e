#pragma once
// The AU-relationship prior (paper Sec. 3.2 B, Eq. 9-10, Table 1): pairwise tables
// p_prior(z_i, z_j) for the pairs C2, either data-free from a Bayesian network whose
// parameters satisfy Table 1's generic constraints, or estimated from AU occurrence labels.
#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "ops/au_losses.h"

namespace auface::au {

// The 8 AUs of the paper's network and footnote 3's pairs.
const std::vector<int>& bn_aus();                    // 1, 2, 4, 6, 7, 12, 15, 17
const std::vector<std::pair<int, int>>& c2_pairs();  // (1,2) (4,7) (6,12) (15,17) (2,6) (2,7) (12,15) (12,17)
bool positively_correlated(int i, int j);            // Table 1

struct PairTable {
  int i = 0, j = 0;
  std::array<std::array<double, 2>, 2> p{};  // p[z_i][z_j], sums to 1
  double cond(int zi, int zj) const;         // p(z_i | z_j)
};

struct Prior {
  std::string source;  // provenance
  std::vector<PairTable> pairs;
  nlohmann::json extra;  // the network (structure, CPTs) or the label counts
  const PairTable& pair(int i, int j) const;
};

struct BuildOptions {
  double margin = 0.1;  // p(z_i = 1 | z_j = 1) >= 0.5 + margin for positive pairs, <= 0.5 - margin for negative
};

// Data-free prior: maximum-entropy joint over the 8 AUs subject to Table 1's constraints
// (both directions of every pair in C2, with the margin), exact over 2^8 states; then the
// Bayesian network with the structure documented in prior.cpp takes its conditionals from
// that joint (maximum likelihood), and the pairwise tables are the network's marginals.
// Throws Error if the result violates a constraint.
Prior build_prior(const BuildOptions& o = {});

// From labels: label tables as au/labels.h reads them (AU columns "AU1", "AU12", "1", "12";
// cells 0, 1, 9 or empty = not coded). Other columns are ignored. Counts with
// add-`smoothing` (Laplace) per cell, over rows where both AUs are coded.
Prior prior_from_labels(const std::vector<std::string>& csv_files, double smoothing = 1.0);

nlohmann::json prior_to_json(const Prior& p);
Prior prior_from_json(const nlohmann::json& j, const std::string& what);
void save_prior(const Prior& p, const std::string& path);  // temporary file, then rename
Prior load_prior(const std::string& path);

// Eq. 10's pairs for a model: the prior's pairs whose two AUs are both among au_ids (the
// model's FACS numbers, in its AU order), as indices into that order with the conditionals.
std::vector<ops::CorrPair> corr_pairs(const Prior& prior, const std::vector<int32_t>& au_ids);

}  // namespace auface::au
