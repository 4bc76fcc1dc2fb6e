#include "corpus.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "error.h"
#include "io/output_folder.h"
#include "io/video.h"
#include "results/photo_input.h"

namespace auface::app {

namespace fs = std::filesystem;

namespace {

std::string trimmed(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

std::vector<std::string> videos_in(const std::string& folder) {
  std::vector<std::string> v;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    std::error_code fe;
    if (e.is_regular_file(fe) && !fe && io::is_video_file(e.path().string())) v.push_back(e.path().string());
  }
  if (ec) throw InputError("--corpus: cannot list the folder '" + folder + "': " + ec.message());
  std::sort(v.begin(), v.end());
  if (v.empty()) throw InputError("--corpus: the folder '" + folder + "' holds no video files (.mp4, .mov, .mkv, ...)");
  return v;
}

std::vector<std::string> listed_in(const std::string& list) {
  std::ifstream in(list);
  if (!in) throw InputError("--corpus: cannot read the list '" + list + "'");
  const fs::path base = fs::path(list).parent_path();
  std::vector<std::string> v;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    const std::string p = trimmed(line);
    if (p.empty() || p[0] == '#') continue;
    const std::string path = fs::path(p).is_absolute() ? p : (base / p).string();
    std::error_code ec;
    if (!fs::exists(path, ec))
      throw InputError("--corpus: '" + list + "' line " + std::to_string(line_no) + ": no such file or folder '" +
                       path + "' (one video or frame folder per line; relative paths from the list's folder)");
    v.push_back(path);
  }
  if (v.empty()) throw InputError("--corpus: the list '" + list + "' names no video");
  return v;
}

}  // namespace

std::vector<CorpusItem> corpus_items(const std::vector<std::string>& inputs) {
  std::vector<std::string> paths;
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      const auto v = videos_in(in);
      paths.insert(paths.end(), v.begin(), v.end());
    } else if (!fs::exists(in, ec)) {
      throw InputError("--corpus: no such file or folder '" + in + "'");
    } else if (io::is_video_file(in)) {
      paths.push_back(in);
    } else {
      const auto v = listed_in(in);
      paths.insert(paths.end(), v.begin(), v.end());
    }
  }
  if (paths.empty()) throw InputError("--corpus: no videos given");
  const std::vector<std::string> names = results::unique_stems(paths);
  std::vector<CorpusItem> items;
  for (size_t i = 0; i < paths.size(); ++i) items.push_back({paths[i], names[i]});
  return items;
}

Shard parse_shard(const std::string& text) {
  const auto bad = [&] {
    return InputError("--shard '" + text +
                      "': give K/N, this machine's share K (0 to N-1) of N, e.g. --shard 0/4 ... --shard 3/4");
  };
  const size_t slash = text.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 == text.size()) throw bad();
  const std::string k = text.substr(0, slash), n = text.substr(slash + 1);
  const auto digits = [](const std::string& s) {
    return s.size() <= 9 && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
  };
  if (!digits(k) || !digits(n)) throw bad();
  Shard s{std::stoi(k), std::stoi(n)};
  if (s.n < 1 || s.k >= s.n) throw bad();
  return s;
}

bool finished_result(const std::string& folder) {
  std::error_code ec;
  const fs::path d(folder);
  return fs::is_regular_file(d / io::kOutputMarker, ec) && fs::is_regular_file(d / "report.json", ec) &&
         fs::is_regular_file(d / "aus.csv", ec);
}

}  // namespace auface::app
