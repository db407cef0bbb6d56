// Small text helpers of the command line: splitting lists and reading numbers strictly.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace runner {

// "a,b,,c" -> {"a", "b", "", "c"}; without keep_empty, {"a", "b", "c"}.
inline std::vector<std::string> split(const std::string& s, char sep, bool keep_empty = true) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(s);
  while (std::getline(in, item, sep))
    if (keep_empty || !item.empty()) out.push_back(item);
  return out;
}

// The non-empty fields of a list: "a,,b" gives a and b.
inline std::vector<std::string> split_fields(const std::string& s, char sep) { return split(s, sep, false); }

// The whole text as a number, or std::invalid_argument naming what it was for and the text.
inline double parse_number(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) throw std::invalid_argument(what + ": '" + text + "' is not a number");
  return v;
}

}  // namespace runner
