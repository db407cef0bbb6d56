// Checks of the files a report writes: PNG headers, XML well-formedness, whole-file reads.
#pragma once

#include <cstdint>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace report_checks {

inline std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Width and height from a PNG's signature and IHDR chunk; nullopt when it is not a PNG.
inline std::optional<std::pair<int, int>> png_size(const std::string& path) {
  const std::string b = read(path);
  if (b.size() < 33 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(12, 4, "IHDR") != 0) return std::nullopt;
  const auto be = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < 4; ++k) v = v << 8 | static_cast<unsigned char>(b[at + k]);
    return static_cast<int>(v);
  };
  return std::make_pair(be(16), be(20));
}

// Empty when the text is well-formed XML (one root, every element closed in order, quoted
// attributes); else what is wrong and where.
inline std::string xml_problem(const std::string& x) {
  std::vector<std::string> open;
  int roots = 0;
  std::size_t at = 0;
  while ((at = x.find('<', at)) != std::string::npos) {
    const auto skip_to = [&](const char* end) {
      const std::size_t e = x.find(end, at);
      if (e == std::string::npos) return false;
      at = e + std::string(end).size();
      return true;
    };
    if (x.compare(at, 4, "<!--") == 0) { if (!skip_to("-->")) return "unclosed comment"; continue; }
    if (x.compare(at, 9, "<![CDATA[") == 0) { if (!skip_to("]]>")) return "unclosed CDATA"; continue; }
    if (x.compare(at, 2, "<?") == 0 || x.compare(at, 2, "<!") == 0) { if (!skip_to(">")) return "unclosed declaration"; continue; }
    const bool closing = x.compare(at, 2, "</") == 0;
    std::size_t p = at + (closing ? 2 : 1);
    const std::size_t name_start = p;
    while (p < x.size() && x[p] != '>' && x[p] != '/' && x[p] != ' ' && x[p] != '\n' && x[p] != '\t' && x[p] != '\r') ++p;
    const std::string name = x.substr(name_start, p - name_start);
    if (name.empty()) return "empty tag name at byte " + std::to_string(at);
    char quote = 0;
    while (p < x.size() && (quote || x[p] != '>')) {
      if (quote) { if (x[p] == quote) quote = 0; }
      else if (x[p] == '"' || x[p] == '\'') quote = x[p];
      else if (x[p] == '<') return "'<' inside the tag " + name + " at byte " + std::to_string(p);
      ++p;
    }
    if (p >= x.size()) return "unclosed tag " + name;
    const bool self_closing = x[p - 1] == '/';
    if (closing) {
      if (open.empty() || open.back() != name) return "</" + name + "> closes " + (open.empty() ? "nothing" : "<" + open.back() + ">");
      open.pop_back();
    } else if (!self_closing) {
      if (open.empty()) ++roots;
      open.push_back(name);
    } else if (open.empty()) {
      ++roots;
    }
    at = p + 1;
  }
  if (!open.empty()) return "<" + open.back() + "> is never closed";
  if (roots != 1) return std::to_string(roots) + " root elements";
  return "";
}

}  // namespace report_checks
