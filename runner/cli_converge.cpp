// `regolith converge FILE`: the scene of a study file over a ladder of fidelity levels,
// through the normal queue (resumable, jobs reused), and what each level costs and misses.
#include <cmath>
#include <cstdio>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "db/store.hpp"
#include "reports/gnuplot.hpp"
#include "reports/output_dir.hpp"
#include "runner/cli.hpp"
#include "runner/commands.hpp"
#include "runner/converge.hpp"
#include "runner/files.hpp"
#include "runner/text.hpp"

namespace runner {
namespace {

struct ConvergeCommand {
  std::string file, db = "regolith.db", out, quantities = "dp,torque,sinkage", slips = "0.2,0.6", levels = "draft,standard,paper",
              around = "draft", reference, format = "table";
  std::vector<std::string> vary;
  int replicates = 3, threads = 0;
  bool no_run = false;
};

// Error against cost (element-steps per job), log-log: one point per level, the Pareto front
// through the levels no cheaper level beats.
void pareto_plot(reports::OutputDir& out, const ConvergeTable& t) {
  reports::DataFile data;
  reports::Plot plot;
  plot.stem = "pareto";
  reports::Panel panel;
  panel.title = "error against cost (reference: " + t.levels[t.reference].name + ")";
  panel.xlabel = "element-steps per job (the cost, free of the machine's load)";
  panel.ylabel = "RMS relative deviation from the reference";
  panel.logx = panel.logy = true;
  std::vector<std::pair<double, double>> pts;
  for (std::size_t l = 0; l < t.levels.size(); ++l) {
    const double cost = t.cost[l].element_steps, err = t.error[l];
    if (static_cast<int>(l) == t.reference || !(cost > 0) || !(err > 0)) continue;
    const int idx = data.block(t.levels[l].name, {{cost, err}});
    panel.layers.push_back({reports::Layer::Style::points, idx, "1:2", t.levels[l].name, static_cast<int>(l), 1});
    pts.emplace_back(cost, err);
  }
  std::sort(pts.begin(), pts.end());
  std::vector<std::vector<double>> front;
  double best = INFINITY;
  for (const auto& [c, e] : pts)
    if (e < best) front.push_back({c, e}), best = e;
  if (front.size() >= 2) panel.layers.push_back({reports::Layer::Style::line, data.block("Pareto front", front), "1:2", "Pareto front", 0, 2});
  if (panel.layers.empty()) {
    std::fprintf(stderr, "regolith converge: no level has both a cost and an error yet: no Pareto plot\n");
    return;
  }
  plot.panels.push_back(panel);
  out.write("pareto.dat", data.str());
  out.write("pareto.gp", reports::gnuplot_script(plot));
  if (const auto gp = reports::find_gnuplot()) {
    try {
      reports::render(*gp, out.staging(), "pareto");
      out.add("pareto.png");
      out.add("pareto.svg");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "regolith converge: the Pareto plot was not rendered: %s\n", e.what());
    }
  } else {
    std::fprintf(stderr, "regolith converge: gnuplot is missing: pareto.gp and pareto.dat are written, not rendered\n");
  }
}

void run_converge(const ConvergeCommand& c) {
  LadderSpec spec;
  spec.presets = split_fields(c.levels, ',');
  spec.around = c.around;
  spec.vary = c.vary;
  spec.replicates = c.replicates;
  spec.slips.clear();
  for (const std::string& s : split_fields(c.slips, ',')) spec.slips.push_back(parse_number(s, "--slips"));
  const std::vector<fitting::Quantity> qs = converge_quantities(c.quantities);
  const std::vector<std::uint8_t> bytes = read_file(c.file);
  const std::string text(bytes.begin(), bytes.end());
  const Study base = parse_study(text, c.file);  // the file's own errors, with its line numbers
  std::vector<std::string> notes;
  std::vector<Level> levels = converge_ladder(text, c.file, spec, &notes);
  for (const std::string& n : notes) std::fprintf(stderr, "converge: %s\n", n.c_str());
  int reference = -1;
  const std::string ref = !c.reference.empty() ? c.reference : !spec.presets.empty() ? spec.presets.back() : levels.back().name;
  for (std::size_t l = 0; l < levels.size(); ++l)
    if (levels[l].name == ref) reference = static_cast<int>(l);
  if (reference < 0) {
    std::string names;
    for (const Level& l : levels) names += (names.empty() ? "" : ", ") + l.name;
    throw std::invalid_argument("--reference '" + ref + "' is not a level (levels: " + names + ")");
  }

  // One study holds the ladder: its jobs are reused across levels and runs, and resumed.
  Study all;
  all.name = base.name + "-converge";
  all.description = "regolith converge of " + c.file + ": levels";
  for (const Level& l : levels) all.description += " [" + l.name + "]";
  all.fidelity = spec.around;
  all.text = "# regolith converge --levels " + c.levels + " --around " + c.around + " --slips " + c.slips + " --replicates " +
             std::to_string(c.replicates);
  for (const std::string& v : c.vary) all.text += " --vary " + v;
  all.text += "\n" + text;
  all.swept = {"slip", "seed"};
  std::set<std::string> seen;
  for (const Level& l : levels)
    for (const StudyJob& j : l.study.jobs)
      if (seen.insert(j.identity).second) {
        StudyJob k = j;
        k.label = "level=" + l.name + " " + j.label;
        all.jobs.push_back(std::move(k));
      }
  const db::AddReport added = add_study_to(all, c.db);
  const bool quiet = c.format == "json";
  if (!quiet)
    std::fprintf(stderr, "converge: %zu levels x %zu slips x %d beds = %zu jobs in study '%s' (%d new, %d reused)\n", levels.size(),
                 spec.slips.size(), c.replicates, all.jobs.size(), all.name.c_str(), added.added, added.reused);
  if (!c.no_run) {
    RunOptions r;
    r.db = c.db;
    r.study = all.name;
    r.threads = c.threads;
    run_jobs(r);
    if (g_exit_code == 130) return;  // stopped: the jobs resume with the next run
  }
  db::Store store = db::Store::open(c.db, false);
  const Loaded loaded = load(store, all.name);
  const ConvergeTable t = converge_table(std::move(levels), loaded, qs, spec.slips, reference);
  const std::string out_dir = c.out.empty() ? all.name : c.out;
  reports::OutputDir out(out_dir);
  const std::string table = converge_text(t);
  out.write("converge.csv", converge_csv(t));
  out.write("converge.txt", table);
  pareto_plot(out, t);
  out.commit();
  if (quiet) std::printf("%s\n", converge_json(t).c_str());
  else std::printf("%s\nwritten: %s/converge.csv, converge.txt, pareto.{dat,gp,png,svg}\n", table.c_str(), out_dir.c_str());
}

}  // namespace

void add_converge_command(CLI::App& app) {
  auto c = std::make_shared<ConvergeCommand>();
  CLI::App* cmd = app.add_subcommand(
      "converge",
      "Measure what each fidelity level costs and how far its results are from the finest one. The scene of a\n"
      "study file (without [sweep]) runs at every level of a ladder -- the presets named by --levels, and\n"
      "one-knob-at-a-time variations (--vary key=v1,v2) around the preset --around -- at each of --slips, on\n"
      "--replicates beds each, through the normal queue (one study '<name>-converge': stopped runs resume,\n"
      "finished jobs are reused). For each level: wall time, element-steps and memory per job; for each\n"
      "quantity and slip: the mean over the beds, their scatter, the deviation from the reference level, its\n"
      "standard error (bed by bed where both levels ran the same seeds) and z, a bias at 95 % when |z| passes\n"
      "Student's t for its degrees of freedom (with two beds that is 12.7: run more beds to tell bias from\n"
      "noise); and, where three levels lie on one refinement path (a varied knob with the level it varies\n"
      "around; the presets along their size scale, a heuristic since every preset knob moves with it), a\n"
      "Richardson estimate at the path's target (size, stiffness and speed scale 1, the real density, an\n"
      "exact step, an endless drive). Writes converge.csv, converge.txt and pareto.png/svg (error\n"
      "against cost, log-log) to --out, and prints the table.\n\n"
      "Example: regolith converge studies/table3_earth.toml --levels draft,standard --vary stiffness_scale=0.4,0.8");
  cmd->add_option("file", c->file, "a study file describing one scene (no [sweep])")->required()->check(CLI::ExistingFile);
  cmd->add_option("--db", c->db, "the store the jobs are queued in and read from")->capture_default_str();
  cmd->add_option("--out", c->out, "folder for converge.csv, converge.txt and the Pareto plot (default: <study name>-converge)");
  cmd->add_option("--quantities", c->quantities, "dp (DP/W), torque (T/(W r)), sinkage, drawbar_pull, comma separated")
      ->capture_default_str();
  cmd->add_option("--slips", c->slips, "slips every level runs at, comma separated")->capture_default_str();
  cmd->add_option("--levels", c->levels, "presets on the ladder, comma separated (empty: only the --vary levels)")->capture_default_str();
  cmd->add_option("--around", c->around, "the preset the --vary levels change one knob of")->capture_default_str();
  cmd->add_option("--vary", c->vary, "key=v1,v2,...: one level per value with that study key set (repeatable)");
  cmd->add_option("--reference", c->reference, "the level deviations are measured from (default: the last of --levels)");
  cmd->add_option("--replicates", c->replicates, "beds (seeds) per level and slip: their scatter is the noise")->capture_default_str();
  cmd->add_option("--threads", c->threads, "worker threads (0 = all cores)")->capture_default_str();
  cmd->add_flag("--no-run", c->no_run, "queue the jobs and report on those already done, without running any");
  cmd->add_option("--format", c->format, "table or json")->check(CLI::IsMember({"table", "json"}))->capture_default_str();
  cmd->callback([c] { run_converge(*c); });
}

}  // namespace runner
