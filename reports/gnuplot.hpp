// Plots through gnuplot: a data file and a script per plot, both kept beside the pictures so
// a user can restyle and re-render (`gnuplot NAME.gp` writes NAME.png and NAME.svg).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace reports {

// Blocks of whitespace-separated numbers; gnuplot addresses them with `index`.
class DataFile {
 public:
  // Adds a block of rows (NaN written as '?', gnuplot's missing value) and returns its index.
  int block(const std::string& comment, const std::vector<std::vector<double>>& rows);
  const std::string& str() const { return text_; }

 private:
  std::string text_;
  int blocks_ = 0;
};

struct Layer {
  enum class Style {
    error_points,  // columns x:y:dy, points with vertical error bars
    line,          // x:y
    band,          // x:lo:hi, a translucent filled band
    points,        // x:y
  };
  Style style = Style::line;
  int index = 0;          // block of the data file
  std::string columns;    // gnuplot `using`, "1:2:3"
  std::string title;      // empty: not in the key
  int colour = 0;         // entry of the palette
  int dash = 1;           // gnuplot dash type
};

struct Panel {
  std::string title, xlabel, ylabel;
  bool logx = false, logy = false;
  std::optional<std::array<double, 2>> xrange, yrange;
  std::vector<std::array<double, 2>> shade_x;  // x intervals shaded grey (an averaging window)
  std::string shade_label;                     // what the shading means, in the key
  std::vector<Layer> layers;
  bool zero_line = false;                      // y = 0 drawn
};

struct Plot {
  std::string stem;   // file names: STEM.dat, STEM.gp, STEM.png, STEM.svg
  std::string title;  // of a multi-panel plot: leads the first panel's title
  std::vector<Panel> panels;  // stacked top to bottom
  int width = 1600, height = 1000;  // pixels of the PNG (and the SVG's nominal size)
};

// The script: reads STEM.dat beside it, writes STEM.png and STEM.svg.
std::string gnuplot_script(const Plot& p);
extern const std::vector<std::string> kPalette;  // "#rrggbb"

// The gnuplot executable: $REGOLITH_GNUPLOT when set (empty = none), else `gnuplot` on PATH.
std::optional<std::string> find_gnuplot();
// Runs `gnuplot STEM.gp` in dir; throws std::runtime_error with gnuplot's messages on failure.
void render(const std::string& gnuplot, const std::string& dir, const std::string& stem);

}  // namespace reports
