// `regolith report` and `regolith demo` end to end, through the executable: every file the
// report promises, parsed and checked, on the tiny study.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "db/sqlite.hpp"
#include "reports/csv.hpp"
#include "reports/html.hpp"
#include "tests/reports/checks.hpp"
#include "tests/runner/process.hpp"

namespace {

namespace fs = std::filesystem;
using report_checks::png_size;
using report_checks::read;
using report_checks::xml_problem;
using test_process::run;
using test_process::TempDir;

const std::string kTiny = std::string(REGOLITH_SOURCE_DIR) + "/studies/tiny.toml";

reports::CsvTable csv(const std::string& path) {
  EXPECT_TRUE(fs::exists(path)) << path;
  return reports::parse_csv(read(path));
}

bool has(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

std::vector<std::string> files_under(const fs::path& dir, const std::string& ext) {
  std::vector<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path().string());
  return out;
}

// Every link of index.html names a file inside the folder.
void links_resolve(const fs::path& dir) {
  const std::string html = read((dir / "index.html").string());
  const auto targets = reports::html_targets(html);
  EXPECT_GT(targets.size(), 10u);
  for (const std::string& t : targets) {
    EXPECT_EQ(t.find(".."), std::string::npos) << t;
    EXPECT_EQ(t.find(':'), std::string::npos) << t;  // no scheme: nothing from elsewhere
    EXPECT_TRUE(fs::is_regular_file(dir / t)) << t << " is linked from index.html but not in " << dir;
  }
  EXPECT_EQ(html.find("<script"), std::string::npos);
}

// What a report of the tiny study holds when every job is done and gnuplot is there.
void check_full_report(const fs::path& dir, int jobs) {
  links_resolve(dir);
  const auto j = csv((dir / "jobs.csv").string());
  for (const char* c : {"job_id", "label", "status", "slip [-]", "gravity [m/s^2]", "mass [kg]", "drawbar_pull_N_mean [N]",
                        "drawbar_pull_N_se [N]", "torque_Nm_mean [N m]", "dp_over_w [-]", "sinkage_m_mean [m]", "wall_seconds [s]"})
    EXPECT_TRUE(has(j.header, c)) << c;
  ASSERT_EQ(j.rows.size(), static_cast<std::size_t>(jobs));
  const auto col = [&](const reports::CsvTable& t, const std::string& name) {
    return static_cast<std::size_t>(std::find(t.header.begin(), t.header.end(), name) - t.header.begin());
  };
  for (const auto& r : j.rows) {
    EXPECT_EQ(r[col(j, "status")], "done");
    EXPECT_NO_THROW((void)std::stod(r[col(j, "drawbar_pull_N_mean [N]")]));
    // series/JOB.csv of every job, with the declared columns and the study's length
    const auto s = csv((dir / ("series/job-" + r[0] + ".csv")).string());
    EXPECT_EQ(s.header, (std::vector<std::string>{"t [s]", "x [m]", "drawbar_pull [N]", "vertical [N]", "torque [N m]", "torque_paper [N m]",
                                                  "sinkage [m]", "lug_sinkage [m]", "slip [-]"}));
    EXPECT_EQ(s.rows.size(), 50u);  // series_points of tiny.toml
  }
  const auto c = csv((dir / "curves.csv").string());
  EXPECT_EQ(c.header, (std::vector<std::string>{"quantity", "unit", "group", "model", "slip [-]", "value", "se", "band_lo", "band_hi"}));
  ASSERT_FALSE(c.rows.empty());
  for (const auto& r : c.rows) {
    const double v = std::stod(r[5]), lo = std::stod(r[7]), hi = std::stod(r[8]);
    EXPECT_LE(lo, v);
    EXPECT_GE(hi, v);
  }
  const auto f = csv((dir / "fits.csv").string());
  EXPECT_EQ(f.header, (std::vector<std::string>{"group", "quantity", "model", "parameter", "value", "se", "unit", "points", "r2", "rmse",
                                                "aicc", "loo_rmse", "converged", "equation"}));
  EXPECT_FALSE(f.rows.empty());
  const auto s = csv((dir / "surrogate.csv").string());
  for (const char* h : {"quantity", "unit", "group", "gravity", "charge_scale", "slip", "value", "se", "extrapolation"}) EXPECT_TRUE(has(s.header, h)) << h;
  EXPECT_EQ(s.rows.size(), 5u * 2u * 21u);  // quantities x groups x slip grid

  // The seven plots (the time series once per group), each as data, script, PNG and SVG.
  std::vector<std::string> stems{"drawbar_pull", "torque", "normalised", "sinkage", "dynamic_sinkage", "charge_ratio"};
  for (const std::string& p : files_under(dir / "plots", ".gp"))
    if (fs::path(p).stem().string().starts_with("series_job")) stems.push_back(fs::path(p).stem().string());
  EXPECT_EQ(stems.size(), 6u + 2u);
  for (const std::string& stem : stems)
    for (const char* ext : {".dat", ".gp", ".png", ".svg"}) EXPECT_TRUE(fs::is_regular_file(dir / "plots" / (stem + ext))) << stem << ext;
  EXPECT_EQ(png_size((dir / "plots/drawbar_pull.png").string()), std::make_pair(1600, 1000));
  EXPECT_EQ(png_size((dir / "plots/normalised.png").string()), std::make_pair(1600, 1800));
  // Particle pictures: speed, displacement, trajectories and force network per group.
  int pictures = 0;
  for (const std::string& p : files_under(dir / "pictures", ".png")) {
    const auto size = png_size(p);
    ASSERT_TRUE(size) << p;
    EXPECT_EQ(size->first, 1600) << p;
    EXPECT_TRUE(fs::is_regular_file(fs::path(p).replace_extension(".svg"))) << p;
    ++pictures;
  }
  EXPECT_EQ(pictures, 2 * 4);
  for (const char* kind : {"_speed", "_displacement", "_trajectories", "_forces"}) {
    bool found = false;
    for (const std::string& p : files_under(dir / "pictures", ".png")) found = found || p.find(kind) != std::string::npos;
    EXPECT_TRUE(found) << kind;
  }
  for (const std::string& p : files_under(dir, ".png")) EXPECT_TRUE(png_size(p)) << p << " is not a PNG";
  for (const std::string& p : files_under(dir, ".svg")) EXPECT_EQ(xml_problem(read(p)), "") << p;
  const auto vtp = files_under(dir / "snapshots", ".vtp");
  EXPECT_EQ(vtp.size(), 2u * 3u * 2u);  // groups x snapshots x (grains, forces)
  for (const std::string& p : vtp) {
    const std::string x = read(p);
    EXPECT_EQ(xml_problem(x), "") << p;
    EXPECT_NE(x.find("<VTKFile type=\"PolyData\""), std::string::npos) << p;
  }
  for (const std::string& p : files_under(dir, ".vtp"))
    if (p.find("grains") != std::string::npos) {
      EXPECT_NE(read(p).find("Name=\"body\""), std::string::npos) << p;
    }
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().filename().string().find(".report-"), std::string::npos) << e.path();
}

}  // namespace

TEST(Demo, RunsTheTinyStudyStartToFinishAndReusesItTheSecondTime) {
  TempDir tmp;
  const fs::path out = tmp / "tiny";
  auto r = run("demo --study " + kTiny + " --out " + out.string() + " --threads 2", true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("6 jobs, 6 new"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("DP/W"), std::string::npos) << r.out;  // the summary table
  EXPECT_NE(r.out.find("gravity=1.63 charge_scale=1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Open " + (out / "index.html").string()), std::string::npos) << r.out;
  EXPECT_TRUE(fs::is_regular_file(out / "regolith.db"));
  check_full_report(out, 6);
  // Again: every finished job is reused, nothing runs, and the report is written anew.
  r = run("demo --study " + kTiny + " --out " + out.string() + " --threads 2", true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("6 jobs, 0 new, 6 already"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0 done, 0 failed attempts"), std::string::npos) << r.out;
  check_full_report(out, 6);
  // A study file that is not there is named.
  r = run("demo --study " + (tmp / "nope.toml") + " --out " + (tmp / "x"), true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("nope.toml"), std::string::npos) << r.out;
}

TEST(Report, ListsFailedJobsRendersTheRestAndNeedsNoGnuplotForItsData) {
  TempDir tmp;
  const std::string db = tmp / "r.db";
  ASSERT_EQ(run("study add " + kTiny + " --db " + db).code, 0);
  ASSERT_EQ(run("run --threads 2 --max-jobs 2 --db " + db).code, 0);
  {  // one of the jobs not run failed, as the engine's guards record it
    db::Connection c(db, db::Connection::Mode::read_write);
    c.exec("UPDATE jobs SET status = 'failed', attempts = 3, error = 'overlap guard: element 12 overlaps 40 % of its radius' "
           "WHERE id = (SELECT min(id) FROM jobs WHERE status = 'pending')");
  }
  {  // the finished jobs' snapshots as a store older than schema 4 has them, and one damaged
    db::Connection c(db, db::Connection::Mode::read_write);
    c.exec("UPDATE snapshots SET element_body = NULL, contact_pairs = NULL");
    c.exec("UPDATE snapshots SET element_data = zeroblob(10) WHERE idx = 1");
  }
  // Without gnuplot: CSV, scripts and pictures, and a message naming the package.
  const fs::path plain = tmp / "plain";
  setenv("REGOLITH_GNUPLOT", "", 1);
  auto r = run("report tiny --db " + db + " --out " + plain.string(), true);
  unsetenv("REGOLITH_GNUPLOT");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("gnuplot-nox"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("snapshot 1 is damaged"), std::string::npos) << r.out;
  EXPECT_FALSE(files_under(plain / "plots", ".gp").empty());
  EXPECT_FALSE(files_under(plain / "plots", ".dat").empty());
  EXPECT_TRUE(files_under(plain / "plots", ".png").empty());
  EXPECT_FALSE(files_under(plain / "pictures", ".png").empty());
  links_resolve(plain);
  const auto jobs = csv((plain / "jobs.csv").string());
  ASSERT_EQ(jobs.rows.size(), 6u);
  int done = 0, failed = 0, pending = 0;
  for (const auto& row : jobs.rows) {
    done += row[2] == "done", pending += row[2] == "pending";
    if (row[2] == "failed") {
      ++failed;
      EXPECT_NE(row[3].find("overlap guard"), std::string::npos);
    }
  }
  EXPECT_EQ(done, 2);
  EXPECT_EQ(failed, 1);
  EXPECT_EQ(pending, 3);
  const std::string html = read((plain / "index.html").string());
  EXPECT_NE(html.find("overlap guard: element 12"), std::string::npos);
  EXPECT_NE(html.find("not done"), std::string::npos);

  // With gnuplot: the plots of the finished jobs, into a folder that already holds a report.
  r = run("report tiny --db " + db + " --out " + plain.string(), true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("gnuplot-nox"), std::string::npos) << r.out;
  EXPECT_FALSE(files_under(plain / "plots", ".png").empty());
  links_resolve(plain);
  for (const auto& e : fs::directory_iterator(plain)) EXPECT_EQ(e.path().filename().string().find(".report-"), std::string::npos);

  // A folder that cannot be written: a clear error, nothing left behind.
  std::ofstream(tmp / "a-file") << "x";
  r = run("report tiny --db " + db + " --out " + (tmp / "a-file") + "/report", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("cannot write the report into " + (tmp / "a-file") + "/report"), std::string::npos) << r.out;
  EXPECT_EQ(read(tmp / "a-file"), "x");
  r = run("report tiny --db " + db + " --out /proc/regolith-report", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("/proc/regolith-report"), std::string::npos) << r.out;
  // An unknown study is named.
  r = run("report nosuch --db " + db + " --out " + (tmp / "n"), true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("no study named 'nosuch'"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(tmp / "n"));
}
