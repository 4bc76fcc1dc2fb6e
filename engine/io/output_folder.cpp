#include "io/output_folder.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::io {

namespace fs = std::filesystem;

namespace {

bool inside(const fs::path& p, const fs::path& folder) {
  std::error_code ec;
  const fs::path a = fs::weakly_canonical(fs::absolute(p), ec), b = fs::weakly_canonical(fs::absolute(folder), ec);
  auto ai = a.begin();
  for (auto bi = b.begin(); bi != b.end(); ++bi, ++ai)
    if (ai == a.end() || *ai != *bi) return false;
  return true;
}

fs::path sibling(const fs::path& dest, const char* kind) {
  static std::atomic<int> counter{0};
  return dest.parent_path() / ("." + dest.filename().string() + "." + kind + "." + std::to_string(getpid()) + "." +
                               std::to_string(counter++));
}

// Temporary and old folders beside `dest` that runs killed by a signal left (".<name>.tmp.PID.N",
// ".<name>.old.PID.N" of a process that no longer exists): removed (issue 38, item 18).
void remove_stale_siblings(const fs::path& dest) {
  std::error_code ec;
  const std::string name = "." + dest.filename().string() + ".";
  for (const auto& e : fs::directory_iterator(dest.parent_path(), ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind(name, 0) != 0) continue;
    const std::string rest = f.substr(name.size());  // "tmp.PID.N" or "old.PID.N"
    if (rest.rfind("tmp.", 0) != 0 && rest.rfind("old.", 0) != 0) continue;
    const std::string pid_text = rest.substr(4, rest.find('.', 4) - 4);
    if (pid_text.empty() || pid_text.size() > 9 || pid_text.find_first_not_of("0123456789") != std::string::npos)
      continue;
    const pid_t pid = pid_t(std::stol(pid_text));
    if (pid <= 0 || pid == getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code rm;
    fs::remove_all(e.path(), rm);
  }
}

}  // namespace

OutputFolder::OutputFolder(const std::string& destination, bool overwrite, const std::vector<std::string>& inputs,
                           const std::string& command, Resumable resumable)
    : command_(command), resumable_(resumable) {
  if (destination.empty()) throw InputError(command + ": no output folder (-o DIR)");
  dest_ = fs::absolute(fs::path(destination)).lexically_normal();
  if (dest_.filename().empty()) dest_ = dest_.parent_path();  // "out/" -> "out"
  std::error_code ec;
  if (fs::exists(dest_, ec)) {
    if (!fs::is_directory(dest_, ec))
      throw InputError(command + ": output '" + destination + "' exists and is not a folder: give a folder for -o");
    const bool empty = fs::is_empty(dest_, ec);
    // auface's: the marker alone (a report.json of the user's says nothing; issue 38, item 6).
    const bool ours = fs::exists(dest_ / kOutputMarker, ec);
    if (!empty && !ours && !overwrite)
      throw InputError(command + ": output folder '" + destination +
                       "' holds files auface did not write; it would be replaced whole: give a new or empty folder, "
                       "or --overwrite");
  }
  for (const auto& in : inputs)
    if (!in.empty() && inside(in, dest_))
      throw InputError(command + ": input '" + in + "' lies inside the output folder '" + destination +
                       "', which is replaced whole: move it or give another -o");
  fs::create_directories(dest_.parent_path(), ec);
  if (ec) throw InputError(command + ": cannot create the folder of '" + destination + "': " + ec.message());
  remove_stale_siblings(dest_);
  if (resumable_.enabled) {
    open_partial();
    return;
  }
  tmp_ = sibling(dest_, "tmp");
  if (!fs::create_directory(tmp_, ec) || ec)
    throw InputError(command + ": cannot write beside '" + destination + "': " + (ec ? ec.message() : "exists") +
                     " (is the folder writable?)");
}

void OutputFolder::open_partial() {
  tmp_ = dest_.parent_path() / ("." + dest_.filename().string() + ".partial");
  std::error_code ec;
  fs::create_directory(tmp_, ec);
  if (ec || !fs::is_directory(tmp_, ec))
    throw InputError(command_ + ": cannot write beside '" + dest_.string() + "': " +
                     (ec ? ec.message() : "'" + tmp_.string() + "' is not a folder") + " (is the folder writable?)");
  lock_fd_ = ::open((tmp_ / ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0 || ::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    if (lock_fd_ >= 0) ::close(lock_fd_);
    lock_fd_ = -1;
    const std::string where = tmp_.string();
    tmp_.clear();  // not ours: the destructor leaves it alone
    throw InputError(command_ + ": another auface run is writing into '" + where + "' (the partial results of '" +
                     dest_.string() + "'); wait for it, or give another -o");
  }
  if (fs::is_directory(tmp_ / kPartialRecords, ec) && !fs::is_empty(tmp_ / kPartialRecords, ec)) {
    if (!resumable_.resume) {
      const std::string where = tmp_.string();
      ::close(lock_fd_);
      lock_fd_ = -1;
      tmp_.clear();
      throw InputError(command_ + ": '" + where + "' holds the partial results of an earlier run into '" +
                       dest_.string() + "': add --resume to go on from there, or remove that folder to start over");
    }
    resumed_ = kept_ = true;
    return;
  }
  // An earlier run stopped before it kept anything: start afresh in the same folder.
  for (const auto& e : fs::directory_iterator(tmp_, ec))
    if (e.path().filename() != ".lock") fs::remove_all(e.path(), ec);
}

OutputFolder::~OutputFolder() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
  if (committed_ || tmp_.empty() || kept_) return;
  std::error_code ec;
  fs::remove_all(tmp_, ec);
}

void OutputFolder::commit() {
  {
    std::ofstream m(tmp_ / kOutputMarker);
    m << "written by `auface " << command_ << "`; replaced whole by the next run into this folder\n";
    if (!m) throw Error(command_ + ": cannot write into '" + tmp_.string() + "' (disk full?)");
  }
  // Move an older result aside, the new one in, then drop the old one. Another run committing
  // at the same moment can make a rename fail; retry, so that the last one to commit wins.
  for (int attempt = 0; attempt < 8; ++attempt) {
    std::error_code ec;
    fs::path old;
    if (fs::exists(dest_, ec)) {
      old = sibling(dest_, "old");
      fs::rename(dest_, old, ec);
      if (ec && io::path_exists(dest_)) continue;  // someone else moved or replaced it: look again
      if (ec) old.clear();
    }
    fs::rename(tmp_, dest_, ec);
    if (!ec) {
      committed_ = true;
      if (resumable_.enabled) {  // the partial folder's own files go (the lock is held until the end)
        fs::remove_all(dest_ / kPartialRecords, ec);
        fs::remove(dest_ / ".lock", ec);
      }
      if (!old.empty()) fs::remove_all(old, ec);
      return;
    }
    if (!old.empty() && !io::path_exists(dest_)) fs::rename(old, dest_, ec);  // put the old one back
  }
  throw Error(command_ + ": could not move the results into '" + dest_.string() +
              "' (another run keeps replacing it?); nothing was changed");
}

}  // namespace auface::io
