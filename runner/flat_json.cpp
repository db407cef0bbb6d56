#include "runner/flat_json.hpp"

#include <charconv>
#include <set>
#include <stdexcept>

namespace runner {

std::vector<std::pair<std::string, FlatValue>> read_flat_json(const std::string& text) {
  std::size_t at = 0;
  const auto fail = [&](const std::string& why) -> void {
    throw std::invalid_argument("job parameters are damaged at byte " + std::to_string(at) + ": " + why);
  };
  const auto skip = [&] {
    while (at < text.size() && (text[at] == ' ' || text[at] == '\n')) ++at;
  };
  const auto expect = [&](char c) {
    skip();
    if (at >= text.size() || text[at] != c) fail(std::string("expected '") + c + "'");
    ++at;
  };
  const auto string = [&]() {
    expect('"');
    std::string s;
    while (at < text.size() && text[at] != '"') {
      char c = text[at++];
      if (c == '\\') {
        if (at >= text.size()) fail("escape");
        const char e = text[at++];
        if (e == 'n') c = '\n';
        else if (e == 't') c = '\t';
        else if (e == 'u') {
          if (at + 4 > text.size()) fail("escape");
          c = static_cast<char>(std::stoi(text.substr(at, 4), nullptr, 16));
          at += 4;
        } else c = e;
      }
      s += c;
    }
    expect('"');
    return s;
  };
  const auto scalar = [&]() -> std::string {
    skip();
    const std::size_t from = at;
    while (at < text.size() && std::string(",]}").find(text[at]) == std::string::npos) ++at;
    if (at == from) fail("expected a value");
    return text.substr(from, at - from);
  };
  std::vector<std::pair<std::string, FlatValue>> out;
  std::set<std::string> seen;
  expect('{');
  while (true) {
    skip();
    if (at < text.size() && text[at] == '}') break;
    if (!out.empty()) expect(',');
    const std::string key = string();
    if (!seen.insert(key).second) fail("the key " + key + " is given twice");
    expect(':');
    skip();
    FlatValue v;
    if (at < text.size() && text[at] == '"') {
      v.kind = FlatValue::Kind::string;
      v.text = string();
    } else if (at < text.size() && text[at] == '[') {
      v.kind = FlatValue::Kind::list;
      ++at;
      skip();
      while (at < text.size() && text[at] != ']') {
        if (!v.items.empty()) expect(',');
        skip();
        const bool q = at < text.size() && text[at] == '"';
        v.items.push_back(q ? string() : scalar());
        v.quoted.push_back(q);
        skip();
      }
      expect(']');
    } else {
      v.text = scalar();
    }
    out.emplace_back(key, std::move(v));
  }
  ++at;
  skip();
  if (at != text.size()) fail("text after the object");
  return out;
}

std::string json_number(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

double flat_number(const std::string& key, const FlatValue& v) {
  double x = 0;
  const std::string& t = v.text;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), x);
  if (v.kind != FlatValue::Kind::scalar || r.ec != std::errc() || r.ptr != t.data() + t.size())
    throw std::invalid_argument("job parameters are damaged: " + key + " = '" + t + "' is not a number");
  return x;
}

long long flat_integer(const std::string& key, const FlatValue& v) {
  long long x = 0;
  const std::string& t = v.text;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), x);
  if (v.kind != FlatValue::Kind::scalar || r.ec != std::errc() || r.ptr != t.data() + t.size())
    throw std::invalid_argument("job parameters are damaged: " + key + " = '" + t + "' is not an integer");
  return x;
}

}  // namespace runner
