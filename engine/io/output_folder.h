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

//
// Resumable (a long sequence's fit): the temporary folder has a fixed name,
// `.<name>.partial` beside the destination, locked while a run writes into it (a second run
// is refused), and kept when the run stops after keep() was called (it recorded work that a
// later run may go on from). A later run finds it: with `resume` it takes it over (resumed()),
// without it is refused, naming the folder and --resume; a partial folder with nothing kept
// (the run stopped before its first keep()) is emptied and used afresh.
struct Resumable {
  bool enabled = false;
  bool resume = false;
};

class OutputFolder {
 public:
  OutputFolder(const std::string& destination, bool overwrite, const std::vector<std::string>& inputs,
               const std::string& command, Resumable resumable = {});
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::filesystem::path& path() const { return tmp_; }  // write here
  const std::filesystem::path& destination() const { return dest_; }
  bool resumable() const { return resumable_.enabled; }
  bool resumed() const { return resumed_; }  // an earlier run's kept work is in path()
  // Resumable: path() now holds work worth keeping if this run stops (kept(): since when).
  void keep() { kept_ = resumable_.enabled; }
  bool kept() const { return kept_; }
  void commit();

 private:
  void open_partial();
  std::filesystem::path dest_, tmp_;
  std::string command_;
  Resumable resumable_;
  int lock_fd_ = -1;
  bool committed_ = false, resumed_ = false, kept_ = false;
};

// The folder inside a resumable folder where the command keeps the record of its work (what a
// later run goes on from); work was kept when it holds anything. Removed on commit.
inline constexpr const char* kPartialRecords = ".auface-partial";

inline constexpr const char* kOutputMarker = ".auface-output";

}  // namespace auface::io
