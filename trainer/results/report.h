#pragma once
// `auface report`: one self-contained HTML file (Chart.js, data and pictures inlined; opens
// offline) for fit / reconstruct results, training runs and evaluations (docs/evaluation.md).
#include <string>
#include <vector>

namespace auface::results {

// Each input is a folder or file: a fit / reconstruct result (report.json), a training run
// (metrics.jsonl), an `eval geometry` output (geometry.json) or an `eval aus --json` file.
// Throws InputError when an input is none of these.
std::string build_report(const std::vector<std::string>& inputs, const std::string& title);

}  // namespace auface::results
