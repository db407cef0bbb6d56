#include "runner/scene_options.hpp"

#include <cstdio>
#include <stdexcept>

#include "runner/bed_csv.hpp"
#include "runner/text.hpp"

namespace runner {

dem::scenes::Gsd parse_gsd(const std::string& text) {
  if (text == "li2010-scaled") return dem::scenes::Gsd::li2010_scaled();
  std::vector<dem::scenes::GsdPoint> pts;
  for (const std::string& item : split(text, ',')) {
    const std::vector<std::string> dp = split(item, ':');
    if (dp.size() != 2)
      throw std::invalid_argument("gsd (--gsd): '" + item + "' must be diameter_mm:percent_passing (or use li2010-scaled)");
    pts.push_back({parse_number(dp[0], "gsd (--gsd) diameter") * 1e-3, parse_number(dp[1], "gsd (--gsd) percent passing")});
  }
  return dem::scenes::Gsd(pts);
}

dem::scenes::ShapeTemplate parse_template(const std::string& text, const std::string& name) {
  const std::vector<std::string> parts = split(text, ';');
  if (parts.empty()) throw std::invalid_argument("shape template (--shape-template): empty");
  dem::scenes::ShapeTemplate t;
  t.name = name;
  t.centre = parse_number(parts[0], "shape template (--shape-template) centre fraction");
  for (std::size_t k = 1; k < parts.size(); ++k) {
    const std::vector<std::string> a = split(parts[k], '/');
    if (a.size() != 3) throw std::invalid_argument("shape template (--shape-template): '" + parts[k] + "' must be angle_deg/distance/radius");
    t.lobes.push_back({parse_number(a[0], "shape template angle"), parse_number(a[1], "shape template distance"),
                       parse_number(a[2], "shape template radius")});
  }
  dem::scenes::validate(t);
  return t;
}

std::string shapes_help() {
  std::string s = "Built-in shape templates (centre disk + angular disks, in envelope radii):\n";
  for (const auto& t : dem::scenes::builtin_shapes()) {
    const auto f = dem::scenes::shape_figures(t);
    char line[200];
    std::snprintf(line, sizeof line, "  %-6s %zu angular disk(s), aspect ratio %.2f, perimeter-area fractal dimension %.3f\n",
                  t.name.c_str(), t.lobes.size(), f.aspect_ratio, f.fractal_dimension);
    s += line;
  }
  s += "  (fractal dimension 2 ln(P/4)/ln(A), outline imaged 100 px across its equivalent diameter;\n"
       "   PAPER.md gives 1.098 for the real grains: smooth disk unions come out lower)\n";
  return s;
}

void add_bed_options(CLI::App* cmd, BedOptions& o, bool with_geometry) {
  if (with_geometry) cmd->add_option("--length", o.length, "bin length, m")->capture_default_str();
  auto* depth = cmd->add_option("--depth,--bed-depth", o.depth, "height the packed grains fill before settling, m (PAPER.md: 0.2)");
  if (with_geometry) depth->capture_default_str();  // the wheel test: the preset's unless given
  cmd->add_option("--gsd", o.gsd,
                  "grain-size distribution: li2010-scaled (PAPER.md's 0.5-2.0 mm range with the curve 0.5 mm 0 %,\n"
                  "0.75 mm 20 %, 1.0 mm 45 %, 1.4 mm 75 %, 2.0 mm 100 % passing by mass -- an assumption, the\n"
                  "paper's Fig. 2 is not in its text) or a table 'd_mm:%,d_mm:%,...' from 0 % to 100 %")
      ->capture_default_str();
  cmd->add_option("--shapes", o.shapes, "built-in shape templates the grains are drawn from (lobe1..lobe4)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--shape-template", o.templates,
                  "a user-defined template 'centre;angle/distance/radius;...' (centre-disk radius and angular\n"
                  "disks as fractions of the envelope radius, angles in degrees); repeatable, replaces --shapes");
  cmd->add_option("--shape-model,--shape", o.shape_model, "clump (templates) or disk (one disk per grain; see --rolling-friction)")
      ->check(CLI::IsMember({"clump", "disk"}))
      ->capture_default_str();
  cmd->add_option("--rolling-friction", o.rolling_friction,
                  "rolling resistance mu_r of the elastic-plastic spring model (for --shape-model disk), -")
      ->capture_default_str();
  auto* size = cmd->add_option("--size-scale", o.size_scale, "multiplies every grain diameter (fewer, coarser grains), -");
  if (with_geometry) size->capture_default_str();
  cmd->add_option("--grading-surface", o.grading_surface, "size multiplier at the surface (linear to the bottom), -")
      ->capture_default_str();
  cmd->add_option("--grading-bottom", o.grading_bottom, "size multiplier at the bottom of the bin, -")->capture_default_str();
  cmd->add_option("--mass-model", o.mass_model, "disk (rho pi R^2 per metre, plane strain) or sphere ((4/3) pi R^3 rho)")
      ->check(CLI::IsMember({"disk", "sphere"}))
      ->capture_default_str();
  cmd->add_option("--density", o.density, "grain density, kg/m^3 (Table 2)")->capture_default_str();
  cmd->add_option("--kn", o.kn, "normal contact stiffness, N/m per m of thickness (Table 2: 5e4 kPa = 5e7)")->capture_default_str();
  cmd->add_option("--ks", o.ks, "tangential contact stiffness, N/m per m (Table 2)")->capture_default_str();
  cmd->add_option("--friction", o.friction, "grain friction coefficient mu, - (Table 2)")->capture_default_str();
  cmd->add_option("--damping", o.damping, "critical-damping ratio, normal and tangential, - (Table 2)")->capture_default_str();
  cmd->add_option("--wall-friction", o.wall_friction, "friction of the bin walls, -")->capture_default_str();
  cmd->add_option("--kinetic-ratio", o.kinetic_ratio,
                  "settled when kinetic energy / (weight x one mean element diameter) is below this ...")
      ->capture_default_str();
  cmd->add_option("--unbalanced-ratio", o.unbalanced_ratio, "... and mean |net force| / mean |contact force| below this")
      ->capture_default_str();
  cmd->add_option("--max-settle-steps", o.max_settle_steps,
                  "give up settling after this many steps (0 = twenty times the fall time through the depth)")->capture_default_str();
  cmd->add_option("--dt-safety", o.dt_safety, "time step as a fraction of the critical one, (0, 1]")->capture_default_str();
  cmd->add_option("--seed", o.seed, "seed of the bed")->capture_default_str();
}

CLI::Option* add_bed_csv_option(CLI::App* cmd, BedOptions& o) {
  return cmd->add_option("--bed-csv", o.bed_csv,
                         "settle these disks as the bed instead of building one: CSV of x,y,radius[,body] in m (another code's\n"
                         "bed, or regolith bench --export-bed's; disks sharing a body id are one clump). The floor and the side\n"
                         "walls go at its bounding box, which sets the bin's length and depth; its grains set the GSD. --length,\n"
                         "--depth, --gsd, --shapes, --shape-model, --size-scale, grading and --seed are then not used");
}

dem::scenes::BedSpec bed_spec(const BedOptions& o, double gravity) {
  dem::scenes::BedSpec s;
  s.length = o.length;
  s.depth = o.depth;
  s.dt_safety = o.dt_safety;
  s.gsd = parse_gsd(o.gsd);
  if (!o.templates.empty()) {
    s.shapes.clear();
    for (std::size_t k = 0; k < o.templates.size(); ++k) s.shapes.push_back(parse_template(o.templates[k], "custom" + std::to_string(k + 1)));
  } else {
    s.shapes.clear();
    for (const std::string& n : o.shapes) s.shapes.push_back(dem::scenes::builtin_shape(n));
  }
  s.shape_model = o.shape_model == "disk" ? dem::scenes::ShapeModel::disk : dem::scenes::ShapeModel::clump;
  s.size_scale = o.size_scale;
  s.grading_surface = o.grading_surface;
  s.grading_bottom = o.grading_bottom;
  s.mass_model = o.mass_model == "sphere" ? dem::MassModel::sphere : dem::MassModel::disk;
  s.grain.density = o.density;
  s.grain.kn = o.kn;
  s.grain.ks = o.ks;
  s.grain.friction = o.friction;
  s.grain.damping_ratio = s.grain.damping_ratio_t = o.damping;
  if (o.rolling_friction < 0) throw std::invalid_argument("--rolling-friction = " + std::to_string(o.rolling_friction) + " must be >= 0");
  if (o.rolling_friction > 0) {
    s.grain.rolling = dem::RollingModel::elastic_plastic;
    s.grain.rolling_friction = o.rolling_friction;
  }
  s.wall = s.grain;
  s.wall.name = "bin wall";
  s.wall.boundary = true;
  s.wall.friction = o.wall_friction;
  s.wall.rolling = dem::RollingModel::none;
  s.wall.rolling_friction = 0;
  s.gravity = gravity;
  s.settle.kinetic_ratio = o.kinetic_ratio;
  s.settle.unbalanced_ratio = o.unbalanced_ratio;
  s.settle.max_steps = o.max_settle_steps;
  s.seed = o.seed;
  dem::scenes::validate(s);
  if (!o.bed_csv.empty()) s = dem::scenes::given_bed_spec(read_bed_csv(o.bed_csv, "bed_csv / --bed-csv"), s);
  return s;
}

}  // namespace runner
