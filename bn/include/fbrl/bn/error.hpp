// The typed errors every fbrl module throws. Each message says what is wrong and where.
#pragma once

#include <stdexcept>
#include <string>

namespace fbrl {

/// Root of fbrl's exceptions: catch this to handle any fbrl failure.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An argument outside its domain: a bad size, an unknown name, probabilities not summing to one.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

/// A malformed input file. The message starts with "<source>:<line>: ", or "<source>: " when the
/// file as a whole is wrong (line 0).
class ParseError : public Error {
 public:
  /// The error at line `line` (0: the whole file) of `source`; what() starts with "<source>:<line>:
  /// ".
  ParseError(const std::string& source, int line, const std::string& what)
      : Error(message(source, line, what)), line_(line) {}
  /// The 1-based line of the offending token (0 when the file as a whole is wrong).
  [[nodiscard]] int line() const noexcept { return line_; }

 private:
  static std::string message(const std::string& source, int line, const std::string& what) {
    std::string m = source;
    if (line > 0) {
      m += ':';
      m += std::to_string(line);
    }
    m += ": ";
    m += what;
    return m;
  }
  int line_;
};

/// A computation that cannot go on (for example a belief whose particles all have weight zero).
class NumericalError : public Error {
 public:
  using Error::Error;
};

}  // namespace fbrl
