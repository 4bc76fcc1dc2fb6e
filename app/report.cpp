// auface report INPUT... -o report.html: one self-contained HTML page for results, runs and
// evaluations (trainer/results/report.h).
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli.h"
#include "error.h"
#include "io/atomic_file.h"
#include "results/report.h"

namespace auface::app {

namespace {
// The page replaces -o: refused when that is an input, or an existing file that is not an
// HTML page (`report fit/ -o fit/report.json` would have put HTML over the fit's report).
void check_report_destination(const std::string& out, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const std::string& in : inputs)
    if (fs::exists(in, ec) && fs::equivalent(in, out, ec))
      throw InputError("report: -o '" + out + "' is one of the inputs; give a new file for the page");
  if (!fs::is_regular_file(out, ec)) return;
  std::ifstream f(out, std::ios::binary);
  std::string head(15, '\0');
  f.read(head.data(), std::streamsize(head.size()));
  if (head.rfind("<!DOCTYPE html", 0) != 0 && head.rfind("<!doctype html", 0) != 0)
    throw InputError("report: -o '" + out +
                     "' exists and is not an HTML page; it would be replaced: give a new file (e.g. report.html)");
}
}  // namespace

void register_report(CLI::App& app, Action& action) {
  struct Opt {
    std::vector<std::string> inputs;
    std::string out, title = "auface report";
  };
  auto o = std::make_shared<Opt>();
  CLI::App* sub = app.add_subcommand(
      "report", "One self-contained HTML page for fit / reconstruct results, training runs, evaluations");
  sub->add_option("INPUT", o->inputs,
                  "Result folders or files: fit / reconstruct output (report.json), a training run (metrics.jsonl), "
                  "eval geometry output (geometry.json), eval aus --json files")
      ->required();
  sub->add_option("-o,--output", o->out, "The HTML file to write")->required();
  sub->add_option("--title", o->title, "Page title");
  sub->callback([o, &action] {
    action = [o] {
      check_report_destination(o->out, o->inputs);
      const std::string html = results::build_report(o->inputs, o->title);
      io::write_atomically(o->out, [&](std::ostream& s) { s << html; });
      std::printf("wrote %s (%.1f KB)\n", o->out.c_str(), double(html.size()) / 1024.0);
      return 0;
    };
  });
}

}  // namespace auface::app
