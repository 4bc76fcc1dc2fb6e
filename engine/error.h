#pragma once
// The one exception family of auface. Every message says what was wrong, names the
// thing (file, tensor, option, device) and, where there is one, the fix.
#include <stdexcept>
#include <string>

namespace auface {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// Bad input from the user: an option, a file, a shape. The CLI exits with status 2.
class InputError : public Error {
 public:
  explicit InputError(const std::string& what) : Error(what) {}
};

}  // namespace auface
