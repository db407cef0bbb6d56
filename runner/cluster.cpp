#include "runner/cluster.hpp"

#include "runner/files.hpp"

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace runner {
namespace {

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '\\') o += "\\\\";
    else if (c == '\t') o += "\\t";
    else if (c == '\n') o += "\\n";
    else if (c == '\r') o += "\\r";
    else o += c;
  }
  return o;
}

std::string unescape(const std::string& s, const std::string& where) {
  std::string o;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '\\') {
      o += s[i];
      continue;
    }
    if (++i == s.size()) throw std::runtime_error(where + ": a field ends in a lone backslash");
    const char c = s[i];
    if (c == '\\') o += '\\';
    else if (c == 't') o += '\t';
    else if (c == 'n') o += '\n';
    else if (c == 'r') o += '\r';
    else throw std::runtime_error(where + ": unknown escape \\" + std::string(1, c));
  }
  return o;
}

std::vector<std::string> split_tabs(const std::string& line) {
  std::vector<std::string> f;
  std::size_t at = 0;
  while (true) {
    const std::size_t t = line.find('\t', at);
    f.push_back(line.substr(at, t == std::string::npos ? std::string::npos : t - at));
    if (t == std::string::npos) break;
    at = t + 1;
  }
  return f;
}

constexpr const char* kMagic = "regolith-manifest";

}  // namespace

std::vector<int> lpt_shares(const std::vector<db::NewJob>& jobs, int tasks) {
  if (tasks < 1) throw std::invalid_argument("tasks = " + std::to_string(tasks) + " must be at least 1");
  std::vector<std::size_t> order(jobs.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (jobs[a].cost != jobs[b].cost) return jobs[a].cost > jobs[b].cost;
    return jobs[a].identity < jobs[b].identity;
  });
  std::vector<double> load(static_cast<std::size_t>(tasks), 0.0);
  std::vector<int> count(static_cast<std::size_t>(tasks), 0);
  std::vector<int> share(jobs.size(), 0);
  for (std::size_t k : order) {
    std::size_t best = 0;
    for (std::size_t t = 1; t < load.size(); ++t)
      if (load[t] < load[best] || (load[t] == load[best] && count[t] < count[best])) best = t;
    share[k] = static_cast<int>(best);
    load[best] += jobs[k].cost;
    ++count[best];
  }
  return share;
}

std::string manifest_text(const Manifest& m) {
  std::ostringstream o;
  char cost[40];
  o << kMagic << "\t1\n";
  o << "export\t" << m.export_id << "\n";
  o << "study\t" << escape(m.study) << "\n";
  o << "description\t" << escape(m.description) << "\n";
  o << "fidelity\t" << escape(m.fidelity) << "\n";
  o << "physics\t" << m.physics << "\n";
  o << "tasks\t" << m.tasks << "\n";
  o << "spec\t" << escape(m.spec) << "\n";
  for (const Manifest::Job& j : m.jobs) {
    std::snprintf(cost, sizeof cost, "%.17g", j.job.cost);
    o << "job\t" << j.task << "\t" << j.job.identity << "\t" << cost << "\t" << escape(j.job.label) << "\t"
      << escape(j.job.params) << "\n";
  }
  o << "end\t" << m.jobs.size() << "\n";
  return o.str();
}

Manifest parse_manifest(const std::string& text, const std::string& source) {
  Manifest m;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  bool ended = false, magic = false;
  const auto number = [&](const std::string& s, const std::string& where) {
    std::size_t used = 0;
    long long v = 0;
    try {
      v = std::stoll(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != s.size() || s.empty()) throw std::runtime_error(where + ": '" + s + "' is not a whole number");
    return v;
  };
  while (std::getline(in, line)) {
    ++n;
    const std::string where = source + " line " + std::to_string(n);
    if (ended) throw std::runtime_error(where + ": text after the end line");
    const std::vector<std::string> f = split_tabs(line);
    if (!magic) {
      if (f.size() != 2 || f[0] != kMagic) throw std::runtime_error(source + " is not a regolith manifest (no '" + kMagic + "' line first)");
      if (f[1] != "1") throw std::runtime_error(where + ": manifest format " + f[1] + " is not one this regolith reads (1)");
      magic = true;
      continue;
    }
    const std::string& key = f[0];
    if (key == "job") {
      if (f.size() != 6) throw std::runtime_error(where + ": a job line has 6 fields, this one " + std::to_string(f.size()));
      Manifest::Job j;
      j.task = static_cast<int>(number(f[1], where));
      j.job.identity = f[2];
      char* end = nullptr;
      j.job.cost = std::strtod(f[3].c_str(), &end);
      if (end == f[3].c_str() || *end) throw std::runtime_error(where + ": cost '" + f[3] + "' is not a number");
      j.job.label = unescape(f[4], where);
      j.job.params = unescape(f[5], where);
      if (j.task < 0 || j.task >= m.tasks)
        throw std::runtime_error(where + ": task " + f[1] + " is outside 0-" + std::to_string(m.tasks - 1));
      m.jobs.push_back(j);
      continue;
    }
    if (f.size() != 2)
      throw std::runtime_error(where + ": '" + key + "' takes one field, this line has " + std::to_string(f.size() - 1));
    if (key == "export") m.export_id = f[1];
    else if (key == "study") m.study = unescape(f[1], where);
    else if (key == "description") m.description = unescape(f[1], where);
    else if (key == "fidelity") m.fidelity = unescape(f[1], where);
    else if (key == "physics") m.physics = static_cast<int>(number(f[1], where));
    else if (key == "tasks") m.tasks = static_cast<int>(number(f[1], where));
    else if (key == "spec") m.spec = unescape(f[1], where);
    else if (key == "end") {
      if (number(f[1], where) != static_cast<long long>(m.jobs.size()))
        throw std::runtime_error(where + ": the end line counts " + f[1] + " jobs, the manifest holds " + std::to_string(m.jobs.size()));
      ended = true;
    } else {
      throw std::runtime_error(where + ": unknown line '" + key + "'");
    }
  }
  if (!magic) throw std::runtime_error(source + " is empty, not a regolith manifest");
  if (!ended) throw std::runtime_error(source + " ends early (no end line): it was cut short");
  if (m.export_id.empty()) throw std::runtime_error(source + " has no export line");
  if (m.study.empty()) throw std::runtime_error(source + " has no study line");
  if (m.tasks < 1) throw std::runtime_error(source + ": tasks = " + std::to_string(m.tasks) + ", at least 1 expected");
  return m;
}

Manifest read_manifest(const std::string& path) {
  const std::vector<std::uint8_t> bytes = read_file(path);
  return parse_manifest(std::string(bytes.begin(), bytes.end()), path);
}

std::string shell_quote(const std::string& s) {
  std::string o = "'";
  for (char c : s) {
    if (c == '\'') o += "'\\''";
    else o += c;
  }
  return o + "'";
}

const std::vector<std::string>& run_fact_columns() {
  static const std::vector<std::string> c{"wall_seconds", "bed_seconds", "element_steps_per_s", "memory_bytes"};
  return c;
}

}  // namespace runner
