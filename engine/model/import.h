#pragma once
// Building face models: from ICT-FaceKit's published folder, from a Basel Face Model HDF5
// file (with ICT's AU templates transferred by correspondence), and a tiny procedural model
// for tests.
#include <string>
#include <vector>

#include "model/au_model.h"
#include "model/face_model.h"

namespace auface::model {

struct IctOptions {
  std::string region = "narrow";  // narrow: vertices 0-6705; full: 0-9408 (ICT's "full face area")
  std::vector<int> aus = bp4d_aus();
  int identity_modes = 100;
  MaskOptions masks;
  AlbedoOptions albedo;
};

// `dir` is the ICT-FaceKit folder or its FaceXModel sub-folder. Errors name the missing or
// broken file; nothing is written here.
FaceModel import_ict(const std::string& dir, const IctOptions& o);

struct BfmOptions {
  std::string ict_model;    // an auface model imported from ICT (source of AU templates/masks)
  std::string landmarks;    // 68 BFM vertex indices in iBUG order (text, one per line or spaces)
  int identity_modes = -1;  // -1: all in the file
  int expression_modes = -1;
  MaskOptions masks;  // unused for transferred masks; recorded for provenance
};
// Basel Face Model 2017/2019 layout: /shape, /expression, /color groups with
// model/{mean, pcaBasis, pcaVariance} and representer/{points, cells}.
FaceModel import_bfm(const std::string& path, const BfmOptions& o);

// A deterministic procedural model (a few hundred vertices) for fast unit tests:
// a test fixture, not a face model of anyone.
FaceModel make_test_model();

}  // namespace auface::model
