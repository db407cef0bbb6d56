// CSV as RFC 4180 has it: one header row, fields quoted when they hold a comma, a quote or a
// line break, numbers with enough digits to read back the stored doubles' first 10 figures.
#pragma once

#include <string>
#include <vector>

namespace reports {

class Csv {
 public:
  explicit Csv(std::vector<std::string> header);
  // Lines starting with '#' above the header (what the file holds, its units, its source).
  Csv& comment(const std::string& line);
  Csv& begin_row();
  Csv& cell(const std::string& text);
  Csv& cell(double v);  // NaN and infinities as an empty field
  Csv& cell(long long v);
  Csv& cell(int v) { return cell(static_cast<long long>(v)); }
  // Throws std::logic_error when the last row has another number of fields than the header.
  std::string str() const;
  std::size_t columns() const { return header_.size(); }

 private:
  std::vector<std::string> header_, comments_;
  std::vector<std::vector<std::string>> rows_;
};

std::string csv_quote(const std::string& field);

// Parses CSV text (comment lines starting with '#' skipped): the header and the rows.
// Throws std::invalid_argument naming the line of a malformed record.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};
CsvTable parse_csv(const std::string& text);

}  // namespace reports
