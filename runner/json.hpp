// A small JSON writer for --format json output: objects, arrays, strings, numbers. Numbers
// are written with 17 significant digits so values survive a round trip.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

namespace runner {

class Json {
 public:
  Json& begin_object() { sep(); out_ += '{'; first_ = true; return *this; }
  Json& end_object() { out_ += '}'; first_ = false; return *this; }
  Json& begin_array() { sep(); out_ += '['; first_ = true; return *this; }
  Json& end_array() { out_ += ']'; first_ = false; return *this; }
  Json& key(std::string_view k) { sep(); quote(k); out_ += ':'; first_ = true; after_key_ = true; return *this; }
  Json& value(std::string_view s) { sep(); quote(s); return *this; }
  Json& value(const char* s) { return value(std::string_view(s)); }
  Json& value(bool b) { sep(); out_ += b ? "true" : "false"; return *this; }
  Json& value(double v) {
    sep();
    if (!std::isfinite(v)) { out_ += "null"; return *this; }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    out_ += buf;
    return *this;
  }
  Json& value(long long v) { sep(); out_ += std::to_string(v); return *this; }
  Json& value(int v) { return value(static_cast<long long>(v)); }
  template <class T>
  Json& field(std::string_view k, const T& v) { key(k); return value(v); }
  const std::string& str() const { return out_; }

 private:
  void sep() {
    if (after_key_) { after_key_ = false; first_ = false; return; }
    if (!first_ && !out_.empty()) out_ += ',';
    first_ = false;
  }
  void quote(std::string_view s) {
    out_ += '"';
    for (char c : s) {
      switch (c) {
        case '"': out_ += "\\\""; break;
        case '\\': out_ += "\\\\"; break;
        case '\n': out_ += "\\n"; break;
        case '\t': out_ += "\\t"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out_ += buf;
          } else {
            out_ += c;
          }
      }
    }
    out_ += '"';
  }
  std::string out_;
  bool first_ = true;
  bool after_key_ = false;
};

}  // namespace runner
