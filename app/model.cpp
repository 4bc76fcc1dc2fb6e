// auface model ...: import, make the test model, inspect.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli.h"
#include "error.h"
#include "model/import.h"

namespace auface::app {

namespace {

std::vector<int> parse_aus(const std::string& s) {
  if (s == "bp4d") return model::bp4d_aus();
  std::vector<int> out;
  if (s == "all") {  // every AU of the table, one per combination of shapes (AU26, not also AU27: jawOpen)
    const auto& table = model::ict_au_table();
    for (size_t i = 0; i < table.size(); ++i) {
      bool seen = false;
      for (size_t j = 0; j < i; ++j) seen = seen || table[j].shapes == table[i].shapes;
      if (!seen) out.push_back(table[i].facs);
    }
    return out;
  }
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      out.push_back(std::stoi(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InputError("--aus: '" + item + "' is not an AU number (use e.g. 1,2,4 or bp4d or all)");
    }
  }
  return out;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void print_summary(const model::FaceModel& m) {
  std::printf("%s\n  %lld vertices, %lld triangles, %lld identity modes, %lld expression shapes, %zu landmarks\n",
              m.name.c_str(), (long long)m.vertices, (long long)m.triangle_count(), (long long)m.identity_modes(),
              (long long)m.expression_shapes(), m.landmarks.size());
  std::printf("  AUs:");
  for (int a : m.au_ids) std::printf(" %d", a);
  std::printf("\n  albedo: %s\n  units: %s; axes: %s\n  source: %s\n", m.albedo_kind.c_str(), m.units.c_str(),
              m.axes.c_str(), m.source.c_str());
}

void register_model_import_ict(CLI::App& parent_app, Action& action) {
  struct Opt {
    std::string dir, out, region = "narrow", aus = "bp4d";
    model::IctOptions ict;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* sub = parent_app.add_subcommand("import-ict",
                                            "Import ICT-FaceKit's FaceXModel folder (OBJ files + vertex_indices.json)");
  sub->add_option("DIR", o->dir, "ICT-FaceKit folder or its FaceXModel folder")->required();
  sub->add_option("-o,--output", o->out, "Model file to write (HDF5)")->required();
  sub->add_option("--region", o->region, "narrow (vertices 0-6705) or full (0-9408)")
      ->check(CLI::IsMember({"narrow", "full"}));
  sub->add_option("--aus", o->aus, "AUs to build: bp4d (default), all, or a list like 1,2,4,12");
  sub->add_option("--identity-modes", o->ict.identity_modes, "Identity modes to keep (0-100)")
      ->check(CLI::Range(0, 100));
  sub->add_option("--mask-threshold", o->ict.masks.threshold, "Mask core: |template| >= T x max (default 0.3)")
      ->check(CLI::Range(0.001, 0.999));
  sub->add_option("--mask-sigma", o->ict.masks.sigma, "Mask falloff along the surface, cm (default 0.5)")
      ->check(positive());
  sub->add_option("--albedo-modes", o->ict.albedo.eigenvectors,
                  "Laplacian eigenvectors per colour channel (default 20)")
      ->check(CLI::Range(0, 200));
  sub->callback([o, &action] {
    action = [o] {
      const auto t0 = std::chrono::steady_clock::now();
      o->ict.region = o->region;
      o->ict.aus = parse_aus(o->aus);
      std::fprintf(stderr, "import-ict: reading %s ...\n", o->dir.c_str());
      const model::FaceModel m = model::import_ict(o->dir, o->ict);
      std::fprintf(stderr, "import-ict: built in %.1f s, writing %s\n", seconds_since(t0), o->out.c_str());
      model::save_model(m, o->out);
      print_summary(m);
      return 0;
    };
  });
}

void register_model_import_bfm(CLI::App& parent_app, Action& action) {
  struct Opt {
    std::string file, out;
    model::BfmOptions bfm;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* sub = parent_app.add_subcommand(
      "import-bfm", "Import a Basel Face Model 2017/2019 HDF5 file, with ICT's AU templates and masks transferred");
  sub->add_option("FILE", o->file, "BFM .h5 file")->required();
  sub->add_option("-o,--output", o->out, "Model file to write (HDF5)")->required();
  sub->add_option("--ict-model", o->bfm.ict_model, "auface model imported from ICT-FaceKit (AU source)")->required();
  sub->add_option("--landmarks", o->bfm.landmarks, "68 BFM vertex indices in iBUG order (text file)")->required();
  sub->add_option("--identity-modes", o->bfm.identity_modes, "Identity modes to keep (default: all)");
  sub->add_option("--expression-modes", o->bfm.expression_modes, "Expression modes to keep (default: all)");
  sub->callback([o, &action] {
    action = [o] {
      const model::FaceModel m = model::import_bfm(o->file, o->bfm);
      model::save_model(m, o->out);
      print_summary(m);
      return 0;
    };
  });
}

void register_model_make_test(CLI::App& parent_app, Action& action) {
  auto out = std::make_shared<std::string>();
  CLI::App* sub = parent_app.add_subcommand("make-test", "Write the tiny procedural test model (a test fixture)");
  sub->add_option("-o,--output", *out, "Model file to write (HDF5)")->required();
  sub->callback([out, &action] {
    action = [out] {
      const model::FaceModel m = model::make_test_model();
      model::save_model(m, *out);
      print_summary(m);
      return 0;
    };
  });
}

void register_model_info(CLI::App& parent_app, Action& action) {
  struct Opt {
    std::string file;
    bool json = false;
  };
  auto o = std::make_shared<Opt>();
  CLI::App* sub = parent_app.add_subcommand("info", "Counts, AUs, units and provenance of a model file");
  sub->add_option("FILE", o->file, "Model file")->required();
  sub->add_flag("--json", o->json, "Machine-readable output");
  sub->callback([o, &action] {
    action = [o] {
      const model::FaceModel m = model::load_model(o->file);
      if (o->json)
        std::cout << model::model_info(m).dump(2) << "\n";
      else
        print_summary(m);
      return 0;
    };
  });
}

}  // namespace

CLI::App* register_model(CLI::App& app, Action& action) {
  CLI::App* model = app.add_subcommand("model", "Face models: import ICT-FaceKit or BFM, make the test model, inspect");
  model->require_subcommand(1);

  register_model_import_ict(*model, action);
  register_model_import_bfm(*model, action);
  register_model_make_test(*model, action);
  register_model_info(*model, action);
  return model;
}

}  // namespace auface::app
