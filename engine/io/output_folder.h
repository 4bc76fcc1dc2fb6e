#pragma once
// An output folder written as one transaction: a command writes every file into a private
// temporary folder beside the destination (unique per process), and commit() moves the
// finished set into place, replacing an older auface output folder whole. A failure before
// commit() removes the temporary folder: nothing new is left behind, and two runs into one
// folder never mix (each rename moves a whole folder; the last to commit wins).
//
// Refused at construction, before any work: a destination that is a file; an existing folder
// that holds files auface did not write (no marker `.auface-output`), unless `overwrite`; an
// input that lies inside the destination (it would be replaced).
#include <filesystem>
#include <string>
#include <vector>

namespace auface::io {

class OutputFolder {
 public:
  OutputFolder(const std::string& destination, bool overwrite, const std::vector<std::string>& inputs,
               const std::string& command);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::filesystem::path& path() const { return tmp_; }  // write here
  const std::filesystem::path& destination() const { return dest_; }
  void commit();

 private:
  std::filesystem::path dest_, tmp_;
  std::string command_;
  bool committed_ = false;
};

inline constexpr const char* kOutputMarker = ".auface-output";

}  // namespace auface::io
