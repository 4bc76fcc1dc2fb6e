// auface prior build | from-labels: the AU-relationship prior tables (Eq. 9-10).
#include <cstdio>

#include "au/prior.h"
#include "cli.h"

namespace auface::app {

void register_prior(CLI::App& app, Action& action) {
  CLI::App* prior = app.add_subcommand("prior", "The AU-relationship prior (pairwise tables for L_au-corr)");
  prior->require_subcommand(1);
  {
    struct Opt {
      std::string out;
      au::BuildOptions build;
    };
    auto o = std::make_shared<Opt>();
    CLI::App* sub = prior->add_subcommand("build", "Data-free: a Bayesian network satisfying Table 1 of the paper");
    sub->add_option("-o,--output", o->out, "Prior file (JSON)")->required();
    sub->add_option("--margin", o->build.margin, "Constraint margin: p(z_i|z_j) >= 0.5 + margin (default 0.1)")
        ->check(CLI::Range(0.001, 0.499));
    sub->callback([o, &action] {
      action = [o] {
        const au::Prior p = au::build_prior(o->build);
        au::save_prior(p, o->out);
        for (const auto& t : p.pairs)
          std::printf("AU%-2d AU%-2d  p(i|j)=%.3f  p(j|i)=%.3f  (%s)\n", t.i, t.j, t.cond(1, 1),
                      t.p[1][1] / (t.p[1][0] + t.p[1][1]),
                      au::positively_correlated(t.i, t.j) ? "positive" : "negative");
        return 0;
      };
    });
  }
  {
    struct Opt {
      std::vector<std::string> files;
      std::string out;
      double smoothing = 1.0;
    };
    auto o = std::make_shared<Opt>();
    CLI::App* sub =
        prior->add_subcommand("from-labels", "Estimate the tables from AU occurrence labels (training folds only)");
    sub->add_option("LABELS", o->files, "CSV files with AU columns (AU1, AU2, ...), values 0, 1 or 9")->required();
    sub->add_option("-o,--output", o->out, "Prior file (JSON)")->required();
    sub->add_option("--smoothing", o->smoothing, "Laplace smoothing count per cell (default 1)")->check(non_negative());
    sub->callback([o, &action] {
      action = [o] {
        au::save_prior(au::prior_from_labels(o->files, o->smoothing), o->out);
        std::printf("wrote %s\n", o->out.c_str());
        return 0;
      };
    });
  }
}

}  // namespace auface::app
