#include "reports/picture.hpp"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <stdexcept>

namespace reports {

std::array<double, 3> colour_of(double t) {
  // Five stops of the viridis scale, interpolated linearly.
  static constexpr double stops[5][3] = {
      {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  if (!std::isfinite(t)) t = 0;
  t = std::clamp(t, 0.0, 1.0) * 4;
  const int k = std::min(3, static_cast<int>(t));
  const double f = t - k;
  std::array<double, 3> c{};
  for (int i = 0; i < 3; ++i) c[i] = ((1 - f) * stops[k][i] + f * stops[k + 1][i]) / 255.0;
  return c;
}

namespace {

constexpr double kTitle = 64, kScale = 120, kMargin = 24;  // pixels

struct Frame {
  double scale, ox, oy;  // pixel = (x - x0) * scale + ox, (y1 - y) * scale + oy
  double px(double x, const Picture& p) const { return (x - p.x0) * scale + ox; }
  double py(double y, const Picture& p) const { return (p.y1 - y) * scale + oy; }
};

std::string tick(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

void text(cairo_t* cr, double x, double y, const std::string& s, double size, bool centred = false) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, centred ? x - e.width / 2 - e.x_bearing : x, y);
  cairo_show_text(cr, s.c_str());
}

void draw(cairo_t* cr, const Picture& p, double width, double height) {
  const double plot_w = width - 2 * kMargin;
  const Frame f{plot_w / (p.x1 - p.x0), kMargin, kTitle};
  const double plot_h = (p.y1 - p.y0) * f.scale;
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_source_rgb(cr, 0, 0, 0);
  text(cr, kMargin, 42, p.title, 28);

  cairo_save(cr);
  cairo_rectangle(cr, f.ox, f.oy, plot_w, plot_h);
  cairo_clip(cr);
  const double range = p.vmax > p.vmin ? p.vmax - p.vmin : 1;
  const bool dim = !p.forces.empty() || !p.paths.empty();  // grains as a backdrop
  // What lies wholly outside the window is left out of the file, not just clipped.
  const auto outside = [&](double xa, double ya, double xb, double yb) {
    return std::max(xa, xb) < p.x0 || std::min(xa, xb) > p.x1 || std::max(ya, yb) < p.y0 || std::min(ya, yb) > p.y1;
  };
  for (const Disk& d : p.disks) {
    if (outside(d.x - d.r, d.y - d.r, d.x + d.r, d.y + d.r)) continue;
    if (!std::isfinite(d.value) || dim) cairo_set_source_rgb(cr, 0.82, 0.82, 0.82);
    else {
      const auto c = colour_of((d.value - p.vmin) / range);
      cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    }
    cairo_arc(cr, f.px(d.x, p), f.py(d.y, p), std::max(0.5, d.r * f.scale), 0, 2 * std::numbers::pi);
    cairo_fill(cr);
  }
  for (const Disk& d : p.solids) {
    if (outside(d.x - d.r, d.y - d.r, d.x + d.r, d.y + d.r)) continue;
    cairo_arc(cr, f.px(d.x, p), f.py(d.y, p), std::max(0.5, d.r * f.scale), 0, 2 * std::numbers::pi);
    cairo_set_source_rgb(cr, 0.55, 0.55, 0.58);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
  }
  for (const auto& poly : p.outlines) {
    if (poly.empty()) continue;
    cairo_move_to(cr, f.px(poly[0][0], p), f.py(poly[0][1], p));
    for (const auto& q : poly) cairo_line_to(cr, f.px(q[0], p), f.py(q[1], p));
    cairo_close_path(cr);
    cairo_set_source_rgba(cr, 0.55, 0.55, 0.58, 0.85);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    cairo_set_line_width(cr, 2);
    cairo_stroke(cr);
  }
  double fmax = 0;
  for (const ForceLine& l : p.forces)
    if (!outside(l.x1, l.y1, l.x2, l.y2)) fmax = std::max(fmax, l.force);  // the scale of what is shown
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (const ForceLine& l : p.forces) {
    if (!(fmax > 0) || l.force < 0.01 * fmax || outside(l.x1, l.y1, l.x2, l.y2)) continue;
    const double t = l.force / fmax;
    const auto c = colour_of(t);
    cairo_set_source_rgb(cr, c[0] * 0.8, c[1] * 0.8, c[2] * 0.8);
    cairo_set_line_width(cr, 0.5 + 9.5 * t);
    cairo_move_to(cr, f.px(l.x1, p), f.py(l.y1, p));
    cairo_line_to(cr, f.px(l.x2, p), f.py(l.y2, p));
    cairo_stroke(cr);
  }
  for (const Path& path : p.paths) {
    if (path.points.size() < 2) continue;
    const auto c = colour_of((path.value - p.vmin) / range);
    cairo_set_source_rgb(cr, c[0], c[1], c[2]);
    cairo_set_line_width(cr, 2.5);
    cairo_move_to(cr, f.px(path.points[0][0], p), f.py(path.points[0][1], p));
    for (const auto& q : path.points) cairo_line_to(cr, f.px(q[0], p), f.py(q[1], p));
    cairo_stroke(cr);
    cairo_arc(cr, f.px(path.points.back()[0], p), f.py(path.points.back()[1], p), 3.5, 0, 2 * std::numbers::pi);
    cairo_fill(cr);
  }
  cairo_restore(cr);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.5);
  cairo_rectangle(cr, f.ox, f.oy, plot_w, plot_h);
  cairo_stroke(cr);

  // Length scale: a bar of a round number of millimetres.
  const double span_mm = (p.x1 - p.x0) * 1000;
  double bar_mm = std::pow(10.0, std::floor(std::log10(span_mm / 5)));
  if (bar_mm * 5 < span_mm / 5) bar_mm *= 5;
  else if (bar_mm * 2 < span_mm / 5) bar_mm *= 2;
  const double y_bar = f.oy + plot_h + 34, x_bar = width - kMargin - bar_mm / 1000 * f.scale;
  cairo_move_to(cr, x_bar, y_bar);
  cairo_line_to(cr, width - kMargin, y_bar);
  cairo_set_line_width(cr, 4);
  cairo_stroke(cr);
  text(cr, x_bar, y_bar + 28, tick(bar_mm) + " mm", 20);

  // Colour scale with its unit (of the grains, the force lines or the paths).
  const bool coloured = (!p.disks.empty() && !dim) || !p.paths.empty() || !p.forces.empty();
  if (coloured) {
    const double sx = kMargin, sy = f.oy + plot_h + 18, sw = std::min(700.0, plot_w * 0.5), sh = 24;
    const double lo = p.forces.empty() ? p.vmin : 0, hi = p.forces.empty() ? p.vmax : fmax;
    cairo_pattern_t* g = cairo_pattern_create_linear(sx, 0, sx + sw, 0);
    for (int k = 0; k <= 8; ++k) {
      const auto c = colour_of(k / 8.0);
      cairo_pattern_add_color_stop_rgb(g, k / 8.0, c[0], c[1], c[2]);
    }
    cairo_rectangle(cr, sx, sy, sw, sh);
    cairo_set_source(cr, g);
    cairo_fill(cr);
    cairo_pattern_destroy(g);
    cairo_set_source_rgb(cr, 0, 0, 0);
    for (int k = 0; k <= 4; ++k) text(cr, sx + sw * k / 4, sy + sh + 24, tick(lo + (hi - lo) * k / 4), 18, true);
    text(cr, sx + sw + 24, sy + 19, p.forces.empty() ? p.value_label : p.force_label, 20);
  }
  if (!p.note.empty()) {
    cairo_set_source_rgb(cr, 0.25, 0.25, 0.25);
    text(cr, kMargin, height - 14, p.note, 17);
  }
}

}  // namespace

void render(const Picture& p, int width, const std::string& png_path, const std::string& svg_path) {
  if (!(p.x1 > p.x0) || !(p.y1 > p.y0)) throw std::runtime_error("picture '" + p.title + "' has an empty window");
  const double w = width;
  const double h = std::ceil(kTitle + (p.y1 - p.y0) * (w - 2 * kMargin) / (p.x1 - p.x0) + kScale);
  {
    cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, static_cast<int>(h));
    cairo_t* cr = cairo_create(s);
    draw(cr, p, w, h);
    cairo_destroy(cr);
    const cairo_status_t st = cairo_surface_write_to_png(s, png_path.c_str());
    cairo_surface_destroy(s);
    if (st != CAIRO_STATUS_SUCCESS) throw std::runtime_error("cannot write " + png_path + ": " + cairo_status_to_string(st));
  }
  cairo_surface_t* s = cairo_svg_surface_create(svg_path.c_str(), w, h);
  cairo_t* cr = cairo_create(s);
  draw(cr, p, w, h);
  cairo_destroy(cr);
  cairo_surface_finish(s);
  const cairo_status_t st = cairo_surface_status(s);
  cairo_surface_destroy(s);
  if (st != CAIRO_STATUS_SUCCESS) throw std::runtime_error("cannot write " + svg_path + ": " + cairo_status_to_string(st));
}

}  // namespace reports
