#include "reports/gnuplot.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace reports {

const std::vector<std::string> kPalette{"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};

int DataFile::block(const std::string& comment, const std::vector<std::vector<double>>& rows) {
  if (blocks_ > 0) text_ += "\n\n";  // two blank lines end a gnuplot index block
  std::string line = comment;  // one comment line, whatever the label holds
  for (char& c : line)
    if (static_cast<unsigned char>(c) < 0x20) c = ' ';
  text_ += "# index " + std::to_string(blocks_) + ": " + line + "\n";
  char b[32];
  for (const auto& r : rows) {
    for (std::size_t k = 0; k < r.size(); ++k) {
      if (std::isfinite(r[k])) std::snprintf(b, sizeof b, "%.9g", r[k]);
      else std::snprintf(b, sizeof b, "?");
      if (k) text_ += ' ';
      text_ += b;
    }
    text_ += "\n";
  }
  if (rows.empty()) text_ += "? ? ? ?\n";  // gnuplot refuses an empty block
  return blocks_++;
}

namespace {

// A string for a gnuplot script: single-quoted (gnuplot substitutes nothing inside those:
// no backquoted commands, no escapes), a quote doubled, control characters as spaces.
std::string quoted(const std::string& s) {
  std::string o = "'";
  for (char c : s) {
    if (c == '\'') o += "''";
    else o += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
  }
  return o + "'";
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

std::string panel_commands(const Plot& p, const Panel& pn) {
  std::ostringstream s;
  s << "unset object\nunset logscale\nset autoscale\n";
  s << "set title " << quoted(pn.title) << "\n";
  s << "set xlabel " << quoted(pn.xlabel) << "\nset ylabel " << quoted(pn.ylabel) << "\n";
  s << "set format x '%g'\nset format y '%g'\n";
  if (pn.logx) s << "set logscale x\n";
  if (pn.logy) s << "set logscale y\n";
  if (pn.xrange) s << "set xrange [" << num((*pn.xrange)[0]) << ":" << num((*pn.xrange)[1]) << "]\n";
  if (pn.yrange) s << "set yrange [" << num((*pn.yrange)[0]) << ":" << num((*pn.yrange)[1]) << "]\n";
  int obj = 1;
  for (const auto& x : pn.shade_x)
    s << "set object " << obj++ << " rectangle from " << num(x[0]) << ", graph 0 to " << num(x[1])
      << ", graph 1 behind fillcolor rgb '#e6e6e6' fillstyle solid 1.0 noborder\n";
  std::vector<std::string> parts;
  const std::string data = quoted(p.stem + ".dat");
  for (const Layer& l : pn.layers) {
    std::string c = data + " index " + std::to_string(l.index) + " using " + l.columns;
    const std::string& colour = kPalette[static_cast<std::size_t>(l.colour) % kPalette.size()];
    switch (l.style) {
      case Layer::Style::error_points:
        c += " with yerrorbars pointtype 7 pointsize 1.6 linewidth 2 linecolor rgb '" + colour + "'";
        break;
      case Layer::Style::line:
        c += " with lines linewidth 3 dashtype " + std::to_string(l.dash) + " linecolor rgb '" + colour + "'";
        break;
      case Layer::Style::band:
        c += " with filledcurves fillstyle transparent solid 0.18 noborder linecolor rgb '" + colour + "'";
        break;
      case Layer::Style::points:
        c += " with points pointtype 7 pointsize 1.4 linecolor rgb '" + colour + "'";
        break;
    }
    c += l.title.empty() ? " notitle" : " title " + quoted(l.title);
    parts.push_back(c);
  }
  if (!pn.shade_x.empty() && !pn.shade_label.empty())  // the shading's key entry
    parts.push_back("NaN with filledcurves fillcolor rgb '#e6e6e6' fillstyle solid 1.0 title " + quoted(pn.shade_label));
  if (pn.zero_line) parts.push_back("0 with lines linecolor rgb '#808080' dashtype 2 linewidth 1 notitle");
  s << "plot ";
  for (std::size_t k = 0; k < parts.size(); ++k) s << (k ? ", \\\n     " : "") << parts[k];
  s << "\n";
  return s.str();
}

}  // namespace

std::string gnuplot_script(const Plot& p) {
  std::ostringstream s;
  s << "# regolith report plot " << p.stem << ". Re-render with: gnuplot " << p.stem << ".gp\n"
    << "# (reads " << p.stem << ".dat, writes " << p.stem << ".png and " << p.stem << ".svg)\n";
  s << "set encoding utf8\nset datafile missing '?'\n";
  s << "set grid linecolor rgb '#d0d0d0'\nset key above box opaque maxcols 1\nset border linewidth 1.5\n";
  s << "set style fill transparent solid 0.18 noborder\nset samples 400\n";
  const int n = static_cast<int>(p.panels.size());
  for (const char* term : {"png", "svg"}) {
    if (std::string(term) == "png")
      s << "\nset terminal pngcairo size " << p.width << "," << p.height << " font 'sans,18' linewidth 1.5 noenhanced\n";
    else
      s << "\nset terminal svg size " << p.width << "," << p.height << " font 'sans,18' linewidth 1.5 noenhanced background rgb 'white'\n";
    s << "set output " << quoted(p.stem + "." + term) << "\n";
    if (n > 1) s << "set multiplot layout " << n << ",1\n";
    for (std::size_t k = 0; k < p.panels.size(); ++k) {
      Panel pn = p.panels[k];
      if (k == 0 && n > 1 && !p.title.empty()) pn.title = p.title + (pn.title.empty() ? "" : ": " + pn.title);  // the plot's title, once
      s << panel_commands(p, pn);
    }
    if (n > 1) s << "unset multiplot\n";
    s << "set output\n";
  }
  return s.str();
}

std::optional<std::string> find_gnuplot() {
  std::error_code ec;
  const auto absolute = [&](const std::string& f) { return std::filesystem::absolute(f, ec).string(); };  // render changes folder
  if (const char* e = std::getenv("REGOLITH_GNUPLOT")) {
    if (*e == 0 || access(e, X_OK) != 0) return std::nullopt;
    return absolute(e);
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  std::string d;
  while (std::getline(dirs, d, ':')) {
    const std::string f = (d.empty() ? "." : d) + "/gnuplot";
    if (access(f.c_str(), X_OK) == 0) return absolute(f);
  }
  return std::nullopt;
}

void render(const std::string& gnuplot, const std::string& dir, const std::string& stem) {
  // Everything the child needs is made before fork(): after it only async-signal-safe calls.
  const std::string log = dir + "/" + stem + ".log", script = stem + ".gp";
  const char* argv[] = {gnuplot.c_str(), script.c_str(), nullptr};
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("cannot start gnuplot for " + script + ": fork failed");
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) dup2(fd, 1), dup2(fd, 2), close(fd);
    if (chdir(dir.c_str()) != 0) _exit(125);
    execv(argv[0], const_cast<char* const*>(argv));
    _exit(127);
  }
  int status = 0;
  pid_t waited;
  while ((waited = waitpid(pid, &status, 0)) < 0 && errno == EINTR) {
  }
  std::ifstream in(log);
  std::stringstream messages;
  messages << in.rdbuf();
  in.close();
  std::error_code ec;
  std::filesystem::remove(log, ec);
  std::string why;
  if (waited < 0) why = "lost track of the gnuplot process";
  else if (WIFSIGNALED(status)) why = "gnuplot was killed by signal " + std::to_string(WTERMSIG(status));
  else if (WEXITSTATUS(status) == 125) why = "cannot enter the folder " + dir;
  else if (WEXITSTATUS(status) == 127) why = "cannot run " + gnuplot;
  else if (WEXITSTATUS(status) != 0) why = "gnuplot exited with status " + std::to_string(WEXITSTATUS(status));
  if (!why.empty()) throw std::runtime_error("gnuplot failed on " + script + ": " + why + (messages.str().empty() ? "" : ": " + messages.str()));
}

}  // namespace reports
