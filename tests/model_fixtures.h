#pragma once
// Face models for tests: the procedural test model (always), ICT-FaceKit imported from
// $AUFACE_ICT_DIR (tools/test.sh unpacks the shared archive there; tests skip without it).
#include <cstdlib>
#include <string>

#include "model/import.h"

namespace auface::test {

inline const model::FaceModel& test_model() {
  static const model::FaceModel m = model::make_test_model();
  return m;
}

inline std::string ict_dir() {
  const char* d = std::getenv("AUFACE_ICT_DIR");
  return d ? d : "";
}

#define AUFACE_REQUIRE_ICT()                                                                      \
  if (::auface::test::ict_dir().empty())                                                          \
  GTEST_SKIP() << "AUFACE_ICT_DIR is not set (tools/test.sh sets it from the shared ICT-FaceKit " \
                  "archive)"

inline const model::FaceModel& ict_model() {
  static const model::FaceModel m = model::import_ict(ict_dir(), model::IctOptions{});
  return m;
}

}  // namespace auface::test
