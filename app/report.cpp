// auface report INPUT... -o report.html: one self-contained HTML page for results, runs and
// evaluations (trainer/results/report.h).
#include <cstdio>

#include "cli.h"
#include "io/atomic_file.h"
#include "results/report.h"

namespace auface::app {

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
      const std::string html = results::build_report(o->inputs, o->title);
      io::write_atomically(o->out, [&](std::ostream& s) { s << html; });
      std::printf("wrote %s (%.1f KB)\n", o->out.c_str(), double(html.size()) / 1024.0);
      return 0;
    };
  });
}

}  // namespace auface::app
