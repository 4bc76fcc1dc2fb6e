// libFuzzer targets, one per parser; AUFACE_FUZZ_TARGET selects which this build is
// (tests/fuzz/CMakeLists.txt builds this file once per target).
#include <dlib/image_processing/shape_predictor.h>
#include <nlohmann/json.hpp>

#include "au/labels.h"
#include "au/prior.h"
#include "data/dataset.h"
#include "eval/mesh_io.h"
#include "frontend/predictor_io.h"
#include "fuzz_common.h"
#include "io/atomic_file.h"
#include "io/csv.h"
#include "io/landmarks.h"
#include "io/safetensors.h"
#include "model/face_model.h"
#include "model/import.h"
#include "render/face_renderer.h"
#include "train/checkpoint_info.h"
#include "train/config.h"

using namespace auface;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string t = AUFACE_FUZZ_TARGET;
  if (t == "pts") return fuzz::run(data, size, ".pts", [](const std::string& p) { io::read_landmarks(p, 68); });
  if (t == "landmarks3d")
    return fuzz::run(data, size, ".pp", [](const std::string& p) { eval::read_landmarks_3d(p, 7); });
  if (t == "obj") return fuzz::run(data, size, ".obj", [](const std::string& p) { eval::read_mesh(p); });
  if (t == "csv")
    return fuzz::run(data, size, ".csv", [](const std::string& p) {
      const au::AuTable a = au::read_au_table(p, au::Role::Predictions);
      const au::AuTable b = au::read_au_table(p, au::Role::Labels);
      au::evaluate(a, b, au::Match::Auto);
    });
  if (t == "params")
    return fuzz::run(data, size, ".json", [](const std::string& p) {
      static const model::FaceModel m = model::make_test_model();
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(io::read_text_file(p, io::kMaxSmallText, "params"));
      } catch (const nlohmann::json::exception&) {
        return;  // not JSON: the CLI reports it before params_from_json sees it
      }
      render::params_from_json(j, m, 224);
    });
  if (t == "prior") return fuzz::run(data, size, ".json", [](const std::string& p) { au::load_prior(p); });
  if (t == "safetensors")  // the file, then a training checkpoint's run metadata (train::CheckpointInfo)
    return fuzz::run(data, size, ".safetensors", [](const std::string& p) {
      const io::SafeTensors st = io::read_safetensors(p);
      if (st.metadata.count("run.step")) train::read_checkpoint_info(st.metadata, p);
    });
  if (t == "model") return fuzz::run(data, size, ".h5", [](const std::string& p) { model::load_model(p); });
  if (t == "config") return fuzz::run(data, size, ".yaml", [](const std::string& p) { train::read_config(p); });
  if (t == "predictor") {  // dlib's shape predictor format, auface's reader (it refuses, never throws)
    dlib::shape_predictor sp;
    frontend::read_shape_predictor(std::string_view(reinterpret_cast<const char*>(data), size), sp);
    return 0;
  }
  if (t == "manifest") return fuzz::run(data, size, ".jsonl", [](const std::string& p) { data::read_manifest(p); });
  return 0;
}
