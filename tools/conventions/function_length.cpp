// Conventions.FunctionLength (docs/conventions.md, "Functions"): no function in trainer/ or app/
// longer than the limit, beyond an allow-list that names each exception and why; and in app/, no
// command's action lambda (`action = [...] { ... }`) over kActionLines: a command's work is a
// named function.
//   function_length ROOT LIMIT ALLOW_LIST [--list N]
// A function is a body at namespace or class scope (member functions defined in a class
// included); its length runs from the first line of its signature to its closing brace, and
// the lambdas inside count with it. Comments, strings and preprocessor lines are blanked first.
// Prints each function over the limit that the allow-list does not name (exit 1), and the
// allow-list entries that name no function over the limit (stale: exit 1 too).
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

// The source with comments, string and character literals (raw strings too) and preprocessor
// lines replaced by spaces; newlines are kept, so offsets keep their line.
std::string blank_non_code(const std::string& s) {
  std::string o = s;
  auto blank = [&](size_t a, size_t b) {
    for (size_t i = a; i < b && i < o.size(); ++i)
      if (o[i] != '\n') o[i] = ' ';
  };
  size_t i = 0;
  bool line_start = true;
  while (i < s.size()) {
    const char c = s[i];
    if (line_start && c == '#') {  // a preprocessor line, with its continuations
      size_t e = i;
      while (e < s.size() && (s[e] != '\n' || (e > 0 && s[e - 1] == '\\'))) ++e;
      blank(i, e);
      i = e;
      continue;
    }
    if (c == '\n') {
      line_start = true;
      ++i;
      continue;
    }
    if (!std::isspace(static_cast<unsigned char>(c))) line_start = false;
    if (c == '/' && i + 1 < s.size() && s[i + 1] == '/') {
      size_t e = s.find('\n', i);
      if (e == std::string::npos) e = s.size();
      blank(i, e);
      i = e;
    } else if (c == '/' && i + 1 < s.size() && s[i + 1] == '*') {
      size_t e = s.find("*/", i + 2);
      e = e == std::string::npos ? s.size() : e + 2;
      blank(i, e);
      i = e;
    } else if (c == 'R' && i + 1 < s.size() && s[i + 1] == '"' &&
               (i == 0 || !(std::isalnum(static_cast<unsigned char>(s[i - 1])) || s[i - 1] == '_'))) {
      const size_t open = s.find('(', i + 2);
      const std::string delim = ")" + s.substr(i + 2, open - (i + 2)) + "\"";
      size_t e = s.find(delim, open);
      e = e == std::string::npos ? s.size() : e + delim.size();
      blank(i + 1, e);
      i = e;
    } else if (c == '"' || (c == '\'' && !(i > 0 && std::isxdigit(static_cast<unsigned char>(s[i - 1]))))) {
      size_t e = i + 1;  // a ' after a hex digit is a digit separator (1'000)
      while (e < s.size() && s[e] != c && s[e] != '\n') e += s[e] == '\\' ? 2 : 1;
      blank(i + 1, e);
      i = e + 1;
    } else {
      ++i;
    }
  }
  return o;
}

struct Function {
  std::string file, name;
  int first = 0, last = 0;
  int lines() const { return last - first + 1; }
};

int g_bad_actions = 0;  // action lambdas over kActionLines

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\n");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\n") - a + 1);
}

bool ident(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

std::string last_word(const std::string& h) {
  size_t e = h.size();
  while (e > 0 && !ident(h[e - 1])) --e;
  size_t b = e;
  while (b > 0 && ident(h[b - 1])) --b;
  return h.substr(b, e - b);
}

// The qualified name before the parameter list of a function head.
std::string function_name(const std::string& head) {
  const size_t p = head.find('(');
  if (p == std::string::npos) return "?";
  size_t e = p;
  while (e > 0 && std::isspace(static_cast<unsigned char>(head[e - 1]))) --e;
  size_t b = e;
  while (b > 0 && (ident(head[b - 1]) || head[b - 1] == ':' || head[b - 1] == '~')) --b;
  return head.substr(b, e - b);
}

enum class Scope { Namespace, Class, Function, Init, Other };

constexpr int kActionLines = 15;

// The action lambdas of a command file: `action = [captures] ... { body }`, as Function rows.
std::vector<Function> action_lambdas(const std::string& code, const std::string& label) {
  std::vector<Function> out;
  for (size_t at = code.find("action = ["); at != std::string::npos; at = code.find("action = [", at + 1)) {
    const size_t open = code.find('{', at);
    if (open == std::string::npos) break;
    int depth = 0;
    size_t end = open;
    for (; end < code.size(); ++end) {
      depth += code[end] == '{' ? 1 : code[end] == '}' ? -1 : 0;
      if (depth == 0) break;
    }
    const int first = 1 + int(std::count(code.begin(), code.begin() + long(at), '\n'));
    const int last = first + int(std::count(code.begin() + long(at), code.begin() + long(end), '\n'));
    out.push_back({label, "action lambda", first, last});
  }
  return out;
}

std::vector<Function> functions_of(const std::string& path, const std::string& label) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string code = blank_non_code(ss.str());
  std::vector<Function> out;
  if (label.rfind("app/", 0) == 0)
    for (const Function& f : action_lambdas(code, label))
      if (f.lines() > kActionLines) {
        std::fprintf(stderr,
                     "function_length: %s:%d: an action lambda of %d lines (limit %d): make its body a named "
                     "run_<command> function\n",
                     label.c_str(), f.first, f.lines(), kActionLines);
        ++g_bad_actions;
      }
  std::vector<Scope> stack;
  std::vector<Function> open;  // the function being read (at most one)
  std::string head;            // the text since the last boundary at namespace or class scope
  int head_line = 0, line = 1;
  auto at_outer = [&] { return stack.empty() || stack.back() == Scope::Namespace || stack.back() == Scope::Class; };
  auto in_init = [&] { return !stack.empty() && stack.back() == Scope::Init; };
  auto reset = [&] { head.clear(), head_line = 0; };
  for (const char c : code) {
    if (c == '\n') ++line;
    if (c == '{') {
      if (at_outer()) {
        const std::string h = trim(head);
        const std::string word = last_word(h);
        const bool has_params = h.find(')') != std::string::npos;
        const bool qualifier =
            word == "const" || word == "override" || word == "final" || word == "noexcept" || word == "mutable";
        const bool ends_ident = !h.empty() && ident(h.back());
        const size_t close = h.rfind(')');
        const bool init_list = close != std::string::npos && h.find(':', close) != std::string::npos;
        if (h.find("namespace") != std::string::npos && !has_params) {
          stack.push_back(Scope::Namespace), reset();
        } else if (!has_params && (h.find("class ") != std::string::npos || h.find("struct ") != std::string::npos ||
                                   h.find("union ") != std::string::npos || h.find("enum ") != std::string::npos)) {
          stack.push_back(Scope::Class), reset();
        } else if (h == "extern") {
          stack.push_back(Scope::Namespace), reset();
        } else if (has_params && !h.empty() && h.back() != '=' && h.back() != ',' &&
                   !(ends_ident && !qualifier && init_list)) {
          stack.push_back(Scope::Function);
          open.push_back({label, function_name(h), head_line, 0});
          reset();
        } else if (ends_ident && init_list) {
          stack.push_back(Scope::Init), head += c;  // a member's brace initialiser in a constructor's list
        } else {
          stack.push_back(Scope::Other);  // an initialiser at namespace or class scope
        }
        continue;
      }
      if (in_init()) head += c;
      stack.push_back(stack.back() == Scope::Init ? Scope::Init : Scope::Other);
      continue;
    }
    if (c == '}') {
      if (stack.empty()) continue;
      const Scope s = stack.back();
      stack.pop_back();
      if (s == Scope::Function && !open.empty()) {
        open.back().last = line;
        out.push_back(open.back());
        open.pop_back();
      }
      if (s == Scope::Init || in_init()) {
        head += c;
      } else if (at_outer() && s != Scope::Other) {
        reset();
      }
      continue;
    }
    if (!at_outer() && !in_init()) continue;
    if (c == ';' && !in_init()) {
      reset();
      continue;
    }
    if (head_line == 0 && !std::isspace(static_cast<unsigned char>(c))) head_line = line;
    head += c;
    // An access specifier ends the head before it.
    const std::string t = trim(head);
    if (t == "public:" || t == "private:" || t == "protected:") reset();
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: function_length ROOT LIMIT ALLOW_LIST [--list N]\n");
    return 2;
  }
  const fs::path root = argv[1];
  const int limit = std::atoi(argv[2]);
  const int list = argc > 5 && std::string(argv[4]) == "--list" ? std::atoi(argv[5]) : 0;
  std::map<std::string, std::string> allowed;  // "file:function" -> why
  {
    std::ifstream a(argv[3]);
    if (!a) {
      std::fprintf(stderr, "function_length: cannot read the allow-list %s\n", argv[3]);
      return 2;
    }
    std::string l;
    while (std::getline(a, l)) {
      const std::string t = trim(l.substr(0, l.find('#')));
      if (t.empty()) continue;
      const size_t why = l.find('#');
      allowed[t] = why == std::string::npos ? "" : trim(l.substr(why + 1));
      if (allowed[t].empty()) {
        std::fprintf(stderr, "function_length: allow-list entry '%s' gives no reason (# why)\n", t.c_str());
        return 1;
      }
    }
  }
  std::vector<Function> all;
  for (const char* dir : {"trainer", "app"})
    for (const auto& e : fs::recursive_directory_iterator(root / dir)) {
      const std::string ext = e.path().extension().string();
      if (!e.is_regular_file() || (ext != ".cpp" && ext != ".h")) continue;
      const std::string label = fs::relative(e.path(), root).generic_string();
      for (Function& f : functions_of(e.path().string(), label)) all.push_back(f);
    }
  std::sort(all.begin(), all.end(), [](const Function& a, const Function& b) {
    return a.lines() != b.lines() ? a.lines() > b.lines() : a.file + a.name < b.file + b.name;
  });
  for (int i = 0; i < list && i < int(all.size()); ++i)
    std::printf("%5d  %s:%s (line %d)\n", all[size_t(i)].lines(), all[size_t(i)].file.c_str(),
                all[size_t(i)].name.c_str(), all[size_t(i)].first);
  int bad = g_bad_actions;
  std::set<std::string> used;
  for (const Function& f : all) {
    if (f.lines() <= limit) continue;
    const std::string key = f.file + ":" + f.name;
    if (allowed.count(key)) {
      used.insert(key);
      continue;
    }
    std::fprintf(stderr,
                 "function_length: %s:%d: %s is %d lines (limit %d): cut it where its phases are, or add it "
                 "to %s with the reason\n",
                 f.file.c_str(), f.first, f.name.c_str(), f.lines(), limit, argv[3]);
    ++bad;
  }
  for (const auto& [key, why] : allowed)
    if (!used.count(key)) {
      std::fprintf(stderr, "function_length: allow-list entry '%s' names no function over %d lines: remove it\n",
                   key.c_str(), limit);
      ++bad;
    }
  double mean = 0;
  for (const Function& f : all) mean += f.lines();
  std::printf("function_length: %zu functions in trainer/ and app/, mean %.1f lines, %d over %d (%zu allowed)\n",
              all.size(), all.empty() ? 0.0 : mean / double(all.size()), bad + int(used.size()), limit, used.size());
  return bad ? 1 : 0;
}
