#include "reports/csv.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace reports {

std::string csv_quote(const std::string& f) {
  if (f.find_first_of(",\"\r\n") == std::string::npos) return f;
  std::string o = "\"";
  for (char c : f) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

Csv::Csv(std::vector<std::string> header) : header_(std::move(header)) {}

Csv& Csv::comment(const std::string& line) {
  std::string one = line;  // a line break would end the comment and start a record
  for (char& c : one)
    if (c == '\n' || c == '\r') c = ' ';
  comments_.push_back(one);
  return *this;
}

Csv& Csv::begin_row() {
  rows_.emplace_back();
  return *this;
}

Csv& Csv::cell(const std::string& text) {
  rows_.back().push_back(csv_quote(text));
  return *this;
}

Csv& Csv::cell(double v) {
  if (!std::isfinite(v)) return cell(std::string());
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  rows_.back().emplace_back(b);
  return *this;
}

Csv& Csv::cell(long long v) {
  rows_.back().push_back(std::to_string(v));
  return *this;
}

std::string Csv::str() const {
  std::string out;
  for (const std::string& c : comments_) out += "# " + c + "\n";
  for (std::size_t k = 0; k < header_.size(); ++k) {
    if (k) out += ',';
    out += csv_quote(header_[k]);
  }
  out += "\n";
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    if (rows_[r].size() != header_.size())
      throw std::logic_error("CSV row " + std::to_string(r + 1) + " has " + std::to_string(rows_[r].size()) + " fields, the header " +
                             std::to_string(header_.size()));
    for (std::size_t k = 0; k < rows_[r].size(); ++k) {
      if (k) out += ',';
      out += rows_[r][k];
    }
    out += "\n";
  }
  return out;
}

CsvTable parse_csv(const std::string& text) {
  CsvTable t;
  std::size_t at = 0, line = 1;
  while (at < text.size()) {
    if (text[at] == '#') {  // a comment line
      while (at < text.size() && text[at] != '\n') ++at;
      ++at, ++line;
      continue;
    }
    std::vector<std::string> rec;
    std::string field;
    const std::size_t start_line = line;
    bool quoted = false, in_quotes = false;
    for (;;) {
      if (at >= text.size()) {
        if (in_quotes) throw std::invalid_argument("CSV line " + std::to_string(start_line) + ": unterminated quoted field");
        rec.push_back(field);
        break;
      }
      const char c = text[at++];
      if (in_quotes) {
        if (c == '"') {
          if (at < text.size() && text[at] == '"') field += '"', ++at;
          else in_quotes = false;
        } else {
          if (c == '\n') ++line;
          field += c;
        }
      } else if (c == '"') {
        if (!field.empty() || quoted) throw std::invalid_argument("CSV line " + std::to_string(line) + ": a quote inside an unquoted field");
        in_quotes = quoted = true;
      } else if (c == ',') {
        rec.push_back(field), field.clear(), quoted = false;
      } else if (c == '\n') {
        rec.push_back(field);
        ++line;
        break;
      } else if (c != '\r') {
        if (quoted) throw std::invalid_argument("CSV line " + std::to_string(line) + ": text after a closing quote");
        field += c;
      }
    }
    if (t.header.empty()) t.header = rec;
    else if (rec.size() != t.header.size())
      throw std::invalid_argument("CSV line " + std::to_string(start_line) + ": " + std::to_string(rec.size()) + " fields, the header has " +
                                  std::to_string(t.header.size()));
    else t.rows.push_back(rec);
  }
  return t;
}

}  // namespace reports
