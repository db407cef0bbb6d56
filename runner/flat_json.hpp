// The canonical job parameters are flat JSON objects: keys in sorted order, each value a
// number, a string, a boolean or a list of numbers or of strings. This reads exactly that
// subset back, so that every job kind's parameters are read by one reader.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace runner {

struct FlatValue {
  enum class Kind { scalar, string, list };
  Kind kind = Kind::scalar;
  std::string text;                // a scalar's text (number, true, false) or a string's value
  std::vector<std::string> items;  // a list's items: strings' values or scalars' texts
  std::vector<bool> quoted;        // per item: it was a string
};

// The object's members in the order written. Throws std::invalid_argument("job parameters
// are damaged at byte N: ...") for anything else, a key given twice included.
std::vector<std::pair<std::string, FlatValue>> read_flat_json(const std::string& text);

// A number as canonical parameters write it: the shortest text that reads back to the same double.
std::string json_number(double v);
// A scalar's text as a double or an integer; throws std::invalid_argument naming the key.
double flat_number(const std::string& key, const FlatValue& v);
long long flat_integer(const std::string& key, const FlatValue& v);

}  // namespace runner
