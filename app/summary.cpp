// auface summary DIR... -o corpus.csv: one row per fit result folder of a corpus (`auface fit
// --corpus`, gathered after every shard is done): its input, frames, faces fitted, failed and
// undecodable frames, the time it covers and took, and per AU the mean intensity and the share
// of frames where it occurs.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "cli.h"
#include "corpus.h"
#include "error.h"
#include "io/atomic_file.h"
#include "io/csv.h"

namespace auface::app {

namespace fs = std::filesystem;

namespace {

// One result folder's figures.
struct Row {
  std::string name, input;
  size_t frames = 0, fitted = 0, undecodable = 0;
  double duration = 0, seconds = 0;
  std::map<int, std::pair<double, double>> au;  // AU id -> (mean _r, share of _c = 1) over fitted rows
};

double number(const std::string& cell, const io::CsvTable& t, size_t row) {
  try {
    size_t used = 0;
    const double v = std::stod(cell, &used);
    if (used == cell.size()) return v;
  } catch (const std::exception&) {}
  throw InputError(t.where(row) + ": '" + cell + "' is not a number (is this auface's aus.csv?)");
}

Row read_result(const fs::path& dir) {
  Row r;
  r.name = dir.filename().string();
  const nlohmann::json rep = io::read_json_file((dir / "report.json").string(), "fit report");
  if (rep.contains("images") && rep["images"].is_array() && !rep["images"].empty() && rep["images"][0].is_string())
    r.input = rep["images"][0].get<std::string>();
  if (rep.contains("undecodable_frames") && rep["undecodable_frames"].is_number_unsigned())
    r.undecodable = rep["undecodable_frames"].get<size_t>();
  for (const char* k : {"prepare_seconds", "seconds", "write_seconds"})
    if (rep.contains(k) && rep[k].is_number()) r.seconds += rep[k].get<double>();
  const io::CsvTable t = io::read_csv((dir / "aus.csv").string());
  const int success = t.column("success"), timestamp = t.column("timestamp");
  if (success < 0) throw InputError("'" + t.path + "' has no success column: not auface's aus.csv");
  std::map<int, std::pair<int, int>> cols;  // AU id -> (_r column, _c column)
  for (size_t c = 0; c < t.header.size(); ++c) {
    const std::string& h = t.header[c];
    if (h.size() == 6 && h.rfind("AU", 0) == 0 && (h.substr(4) == "_r" || h.substr(4) == "_c")) {
      const int id = std::atoi(h.substr(2, 2).c_str());
      auto& p = cols.emplace(id, std::make_pair(-1, -1)).first->second;
      (h.substr(4) == "_r" ? p.first : p.second) = int(c);
    }
  }
  std::map<int, std::pair<double, double>> sums;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const auto& row = t.rows[i];
    ++r.frames;
    if (timestamp >= 0 && !row[size_t(timestamp)].empty())
      r.duration = std::max(r.duration, number(row[size_t(timestamp)], t, i));
    if (row[size_t(success)] != "1") continue;
    ++r.fitted;
    for (const auto& [id, c] : cols) {
      auto& s = sums[id];
      if (c.first >= 0) s.first += number(row[size_t(c.first)], t, i);
      if (c.second >= 0) s.second += number(row[size_t(c.second)], t, i);
    }
  }
  for (const auto& [id, s] : sums)
    r.au[id] = {s.first / double(std::max<size_t>(1, r.fitted)), s.second / double(std::max<size_t>(1, r.fitted))};
  return r;
}

std::string fixed(double v, int digits) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace

std::string corpus_summary(const std::vector<std::string>& dirs, size_t& folders) {
  std::vector<Row> rows;
  for (const std::string& d : dirs) {
    std::error_code ec;
    if (!fs::is_directory(d, ec)) throw InputError("summary: '" + d + "' is not a folder");
    if (finished_result(d)) {
      rows.push_back(read_result(d));
      continue;
    }
    std::vector<fs::path> subs;
    for (const auto& e : fs::directory_iterator(d, ec))
      if (finished_result(e.path().string())) subs.push_back(e.path());
    std::sort(subs.begin(), subs.end());
    if (subs.empty())
      throw InputError("summary: '" + d + "' holds no finished fit result (a folder with report.json and aus.csv " +
                       "written by auface fit)");
    for (const fs::path& p : subs) rows.push_back(read_result(p));
  }
  std::set<int> ids;
  for (const Row& r : rows)
    for (const auto& a : r.au) ids.insert(a.first);
  std::string csv = "name,input,frames,fitted,failed,undecodable,duration_s,seconds";
  for (const char* kind : {"_r_mean", "_c_rate"})
    for (int id : ids) csv += ",AU" + std::string(id < 10 ? "0" : "") + std::to_string(id) + kind;
  csv += "\n";
  for (const Row& r : rows) {
    csv += io::csv_cell(r.name) + "," + io::csv_cell(r.input) + "," + std::to_string(r.frames) + "," +
           std::to_string(r.fitted) + "," + std::to_string(r.frames - r.fitted) + "," + std::to_string(r.undecodable) +
           "," + fixed(r.duration, 3) + "," + fixed(r.seconds, 1);
    for (int kind = 0; kind < 2; ++kind)
      for (int id : ids) {
        const auto it = r.au.find(id);
        csv += ",";
        if (it != r.au.end() && r.fitted) csv += fixed(kind ? it->second.second : it->second.first, 4);
      }
    csv += "\n";
  }
  folders = rows.size();
  return csv;
}

void register_summary(CLI::App& app, Action& action) {
  struct Opt {
    std::vector<std::string> dirs;
    std::string out;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* sub = app.add_subcommand(
      "summary", "One CSV row per fit result of a corpus (auface fit --corpus): frames, failures, mean AUs");
  sub->add_option("DIR", o->dirs, "Corpus folders (their finished result folders) or result folders")->required();
  sub->add_option("-o,--output", o->out, "The CSV file to write")->required();
  sub->callback([o, &action] {
    action = [o] {
      size_t folders = 0;
      const std::string csv = corpus_summary(o->dirs, folders);
      io::write_atomically(o->out, [&](std::ostream& s) { s << csv; });
      std::printf("summary: %zu result folder(s) in %s\n", folders, o->out.c_str());
      return 0;
    };
  });
}

}  // namespace auface::app
