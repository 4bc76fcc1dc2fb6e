#pragma once
// Corpora of many videos (`auface fit --corpus`, `auface summary`): the videos a corpus names,
// the share of them one machine takes (--shard K/N, so that a scheduler -- a Slurm array, GNU
// parallel, xargs -P -- spreads a corpus over machines without any coordination), and the
// summary table gathered from their result folders afterwards.
#include <string>
#include <vector>

namespace auface::app {

// One video (or frame folder) of a corpus and the name of its result folder.
struct CorpusItem {
  std::string input;
  std::string name;  // unique within the corpus: the file's stem, with "_<index>" where stems repeat
};

// The corpus of `inputs`, in order: a video file is itself; a folder is the video files in it
// (sorted by name); any other file is a list, one video or frame folder per line (empty lines
// and lines starting with '#' skipped; relative paths from the list's folder). InputError
// naming the input (and line) for a path that does not exist, a folder without videos, an
// empty corpus.
std::vector<CorpusItem> corpus_items(const std::vector<std::string>& inputs);

// --shard "K/N": this machine's share is every item i with i mod N == K (K from 0 to N-1;
// e.g. $SLURM_ARRAY_TASK_ID with --array=0-(N-1)). InputError for anything else.
struct Shard {
  int k = 0, n = 1;
  bool mine(size_t i) const { return int(i % size_t(n)) == k; }
};
Shard parse_shard(const std::string& text);

// Whether `folder` is a finished fit result (auface's marker, report.json and aus.csv).
bool finished_result(const std::string& folder);

// The summary table (CSV) of the finished result folders in or at `dirs`: per folder its name,
// input, frames (rows), fitted, failed and undecodable frames, the last timestamp, the seconds
// it took, and per AU the mean of _r and the share of _c = 1 over its fitted frames. InputError
// for a folder that is not one and holds none, or a table that is not auface's.
std::string corpus_summary(const std::vector<std::string>& dirs, size_t& folders);

}  // namespace auface::app
