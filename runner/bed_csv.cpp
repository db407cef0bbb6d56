// Beds as CSV: see bed_csv.hpp.
#include "runner/bed_csv.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "runner/files.hpp"

namespace runner {

std::vector<dem::scenes::GivenDisk> read_bed_csv(const std::string& path, const std::string& option) {
  std::ifstream f(path);
  if (!f) throw std::invalid_argument(option + " " + path + ": cannot read the file");
  std::vector<dem::scenes::GivenDisk> disks;
  std::string line;
  bool first = true;
  for (int n = 1; std::getline(f, line); ++n) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    const auto end = line.find_last_not_of(" \t\r");
    if (end == std::string::npos) continue;
    line.erase(end + 1);
    const std::string where = path + ":" + std::to_string(n) + ": ";
    std::vector<std::string> fields;
    for (std::size_t at = 0;;) {
      const auto comma = line.find(',', at);
      fields.push_back(line.substr(at, comma == std::string::npos ? std::string::npos : comma - at));
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
    std::vector<double> v;
    int numbers = 0;
    for (const std::string& field : fields) {
      char* stop = nullptr;
      const double x = std::strtod(field.c_str(), &stop);
      const bool whole = stop != field.c_str() && field.find_first_not_of(" \t", static_cast<std::size_t>(stop - field.c_str())) == std::string::npos;
      if (whole) ++numbers;
      v.push_back(whole && std::isfinite(x) ? x : NAN);
    }
    const bool header = first && numbers == 0;
    first = false;
    if (header) continue;
    if (fields.size() != 3 && fields.size() != 4)
      throw std::invalid_argument(where + "'" + line + "' has " + std::to_string(fields.size()) + " fields; x,y,radius[,body] has 3 or 4");
    for (std::size_t k = 0; k < v.size(); ++k)
      if (std::isnan(v[k])) throw std::invalid_argument(where + "'" + fields[k] + "' is not a finite number");
    dem::scenes::GivenDisk d{v[0], v[1], v[2], -1};
    if (v.size() == 4) {
      if (v[3] < 0 || v[3] > 9007199254740992.0 || v[3] != std::floor(v[3]))
        throw std::invalid_argument(where + "body id '" + fields[3] + "' must be a whole number within 0-2^53");
      d.body = static_cast<std::int64_t>(v[3]);
    }
    if (!(d.r > 0)) throw std::invalid_argument(where + "radius " + fields[2] + " must be > 0");
    disks.push_back(d);
  }
  if (disks.empty()) throw std::invalid_argument(option + " " + path + ": no disks in the file");
  return disks;
}

void write_bed_csv(const std::string& path, const std::vector<dem::scenes::GivenDisk>& disks) {
  std::string text = "x,y,radius,body\n";
  char b[128];
  for (const auto& d : disks) {
    std::snprintf(b, sizeof b, "%.17g,%.17g,%.17g,%lld\n", d.x, d.y, d.r, static_cast<long long>(d.body));
    text += b;
  }
  write_file_atomic(path, text);
}

}  // namespace runner
