// The report's building blocks: CSV, gnuplot scripts, cairo pictures, VTK files, the page,
// and the all-or-nothing output folder.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "reports/csv.hpp"
#include "reports/gnuplot.hpp"
#include "reports/html.hpp"
#include "reports/output_dir.hpp"
#include "reports/picture.hpp"
#include "reports/vtp.hpp"
#include "tests/reports/checks.hpp"

namespace fs = std::filesystem;
using report_checks::png_size;
using report_checks::read;
using report_checks::xml_problem;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("regolith-reports-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(Csv, QuotesWhatNeedsItAndReadsBack) {
  reports::Csv c({"label", "value [N]", "note"});
  c.comment("a comment line");
  c.begin_row().cell("slip=0.1 gravity=9.81").cell(1.5).cell("has, a comma");
  c.begin_row().cell("quote \"inside\"").cell(std::nan("")).cell("two\nlines");
  c.begin_row().cell("big").cell(123456789.0123).cell(42);
  const reports::CsvTable t = reports::parse_csv(c.str());
  ASSERT_EQ(t.header, (std::vector<std::string>{"label", "value [N]", "note"}));
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[0][2], "has, a comma");
  EXPECT_EQ(t.rows[1][0], "quote \"inside\"");
  EXPECT_EQ(t.rows[1][1], "");  // NaN is an empty field
  EXPECT_EQ(t.rows[1][2], "two\nlines");
  EXPECT_DOUBLE_EQ(std::stod(t.rows[2][1]), 123456789.0);  // 10 significant digits
  EXPECT_EQ(t.rows[2][2], "42");
}

TEST(Csv, RefusesRowsThatDoNotFitTheHeader) {
  reports::Csv c({"a", "b"});
  c.begin_row().cell(1);
  EXPECT_THROW((void)c.str(), std::logic_error);
  EXPECT_THROW(reports::parse_csv("a,b\n1,2,3\n"), std::invalid_argument);
  EXPECT_THROW(reports::parse_csv("a,b\n\"open,2\n"), std::invalid_argument);
}

TEST(Gnuplot, ScriptReadsItsDataBlocksAndWritesBothFormats) {
  reports::DataFile d;
  EXPECT_EQ(d.block("first", {{0.1, 1, 0.1}, {0.2, std::nan(""), 0.1}}), 0);
  EXPECT_EQ(d.block("second", {{0.1, 2}}), 1);
  EXPECT_NE(d.str().find("0.2 ? 0.1"), std::string::npos);  // missing values as gnuplot's '?'
  reports::Plot p;
  p.stem = "dp";
  reports::Panel pn;
  pn.title = "a \"quoted\" title";
  pn.layers.push_back({reports::Layer::Style::error_points, 0, "1:2:3", "Earth", 0, 1});
  pn.layers.push_back({reports::Layer::Style::line, 1, "1:2", "", 1, 1});
  p.panels.push_back(pn);
  const std::string s = reports::gnuplot_script(p);
  EXPECT_NE(s.find("'dp.dat' index 0 using 1:2:3 with yerrorbars"), std::string::npos);
  EXPECT_NE(s.find("index 1 using 1:2 with lines"), std::string::npos);
  EXPECT_NE(s.find("set output 'dp.png'"), std::string::npos);
  EXPECT_NE(s.find("set output 'dp.svg'"), std::string::npos);
  EXPECT_NE(s.find("'a \"quoted\" title'"), std::string::npos);
}

TEST(Gnuplot, RendersPngAndSvgOfTheDeclaredSize) {
  const auto gp = reports::find_gnuplot();
  ASSERT_TRUE(gp) << "gnuplot is not installed (scripts/setup installs gnuplot-nox)";
  const fs::path dir = fresh_dir("gnuplot");
  reports::DataFile d;
  d.block("line", {{0, 0}, {1, 1}, {2, 4}});
  reports::Plot p;
  p.stem = "square", p.width = 900, p.height = 600;
  reports::Panel pn;
  pn.layers.push_back({reports::Layer::Style::line, 0, "1:2", "y = x^2", 0, 1});
  pn.shade_x.push_back({0.5, 1.5});
  p.panels = {pn, pn};
  std::ofstream(dir / "square.dat") << d.str();
  std::ofstream(dir / "square.gp") << reports::gnuplot_script(p);
  reports::render(*gp, dir.string(), "square");
  EXPECT_EQ(png_size((dir / "square.png").string()), std::make_pair(900, 600));
  EXPECT_EQ(xml_problem(read((dir / "square.svg").string())), "");
  // Titles are text, never commands: a backquote, quotes and a line break in a label (labels
  // come from shared stores) are drawn, not run.
  const fs::path marker = dir / "ran";
  p.stem = "hostile";
  p.panels[0].title = "it's `touch " + marker.string() + "` \"x\"\nnext line";
  p.panels[0].layers[0].title = "label `touch " + marker.string() + "`";
  std::ofstream(dir / "hostile.dat") << d.str();
  std::ofstream(dir / "hostile.gp") << reports::gnuplot_script(p);
  reports::render(*gp, dir.string(), "hostile");
  EXPECT_FALSE(fs::exists(marker)) << "a label ran as a command";
  EXPECT_TRUE(png_size((dir / "hostile.png").string()));
  // A broken script is an error with gnuplot's message, not a silent empty picture.
  std::ofstream(dir / "bad.gp") << "plot 'no-such-file.dat'\n";
  EXPECT_THROW(reports::render(*gp, dir.string(), "bad"), std::runtime_error);
  fs::remove_all(dir);
}

TEST(Picture, ColourScaleRunsFromDarkBlueToYellow) {
  const auto lo = reports::colour_of(0), hi = reports::colour_of(1), mid = reports::colour_of(0.5);
  EXPECT_NEAR(lo[0], 68 / 255.0, 1e-12);
  EXPECT_NEAR(lo[2], 84 / 255.0, 1e-12);
  EXPECT_NEAR(hi[1], 231 / 255.0, 1e-12);
  EXPECT_NEAR(mid[1], 145 / 255.0, 1e-12);
  EXPECT_EQ(reports::colour_of(-3), lo);  // clamped
  EXPECT_EQ(reports::colour_of(7), hi);
}

TEST(Picture, WritesAPngOfTheWidthAskedAndWellFormedSvg) {
  const fs::path dir = fresh_dir("picture");
  reports::Picture p;
  p.title = "three grains & a wheel <test>";
  p.x0 = 0, p.x1 = 0.1, p.y0 = 0, p.y1 = 0.05;
  p.disks = {{0.01, 0.01, 0.005, 0.0}, {0.03, 0.01, 0.004, 1.0}, {0.05, 0.01, 0.006, std::nan("")}};
  p.value_label = "speed, m/s";
  p.outlines = {{{0.06, 0.02}, {0.09, 0.02}, {0.09, 0.04}}};
  p.forces = {{0.01, 0.01, 0.03, 0.01, 5.0}};
  p.force_label = "contact force, N/m";
  p.paths = {{{{0.01, 0.01}, {0.02, 0.02}}, 0.5}};
  reports::render(p, 1600, (dir / "p.png").string(), (dir / "p.svg").string());
  const auto size = png_size((dir / "p.png").string());
  ASSERT_TRUE(size);
  EXPECT_EQ(size->first, 1600);
  EXPECT_GT(size->second, 1600 / 2);  // the window's aspect (1:2) plus title and scale
  EXPECT_EQ(xml_problem(read((dir / "p.svg").string())), "");
  p.x1 = p.x0;
  EXPECT_THROW(reports::render(p, 800, (dir / "q.png").string(), (dir / "q.svg").string()), std::runtime_error);
  fs::remove_all(dir);
}

TEST(Vtp, PointsAndLinesAreWellFormedWithTheirCounts) {
  reports::VtpPoints pts{{0, 1}, {0, 0}, {0.5f, 0.25f}, {1, 0}, {0, 1}, {2, 3}};
  const std::string a = reports::vtp_points(pts);
  EXPECT_EQ(xml_problem(a), "");
  EXPECT_NE(a.find("NumberOfPoints=\"2\" NumberOfVerts=\"2\""), std::string::npos);
  EXPECT_NE(a.find("Name=\"body\""), std::string::npos);
  reports::VtpLines l{{{0, 0, 1, 0}}, {{3, 4}}};
  const std::string b = reports::vtp_lines(l);
  EXPECT_EQ(xml_problem(b), "");
  EXPECT_NE(b.find("NumberOfPoints=\"2\" NumberOfVerts=\"0\" NumberOfLines=\"1\""), std::string::npos);
  EXPECT_NE(b.find(">\n5 \n</DataArray>"), std::string::npos);  // |(3, 4)| = 5
  pts.r.pop_back();
  EXPECT_THROW(reports::vtp_points(pts), std::invalid_argument);
}

TEST(Html, EscapesTextAndListsItsLinks) {
  reports::Page page("a <study> & more");
  page.paragraph("x < y & \"z\"");
  page.figure("plots/a.png", "plots/a.svg", "caption");
  page.links({{"jobs.csv", "jobs"}});
  const std::string h = page.str();
  EXPECT_NE(h.find("x &lt; y &amp; &quot;z&quot;"), std::string::npos);
  EXPECT_EQ(h.find("<study>"), std::string::npos);
  const auto t = reports::html_targets(h);
  EXPECT_NE(std::find(t.begin(), t.end(), "plots/a.png"), t.end());
  EXPECT_NE(std::find(t.begin(), t.end(), "jobs.csv"), t.end());
  EXPECT_EQ(h.find("http"), std::string::npos);  // nothing from elsewhere
}

TEST(OutputDir, CommitReplacesTheOldReportAndAFailureLeavesItWhole) {
  const fs::path dir = fresh_dir("out");
  std::ofstream(dir / "regolith.db") << "not the report's";
  {
    reports::OutputDir o(dir.string());
    o.write("index.html", "one");
    o.write("plots/a.png", "A");
    o.commit();
  }
  EXPECT_EQ(read((dir / "index.html").string()), "one");
  {
    reports::OutputDir o(dir.string());
    o.write("index.html", "two");
    o.write("plots/b.png", "B");
    // no commit: as if the report failed half way
  }
  EXPECT_EQ(read((dir / "index.html").string()), "one");
  EXPECT_TRUE(fs::exists(dir / "plots/a.png"));
  EXPECT_FALSE(fs::exists(dir / "plots/b.png"));
  {
    reports::OutputDir o(dir.string());
    o.write("index.html", "three");
    o.write("plots/b.png", "B");
    o.commit();
  }
  EXPECT_EQ(read((dir / "index.html").string()), "three");
  EXPECT_FALSE(fs::exists(dir / "plots/a.png"));  // the old report's folder went whole
  EXPECT_TRUE(fs::exists(dir / "plots/b.png"));
  EXPECT_EQ(read((dir / "regolith.db").string()), "not the report's");  // what is not the report's stays
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++entries;
    EXPECT_EQ(e.path().filename().string().find(".report-"), std::string::npos);
  }
  EXPECT_EQ(entries, 4);  // index.html, plots, the store, and the report's list of its entries
  EXPECT_TRUE(fs::exists(dir / ".regolith-report-files"));
  fs::remove_all(dir);
}

TEST(OutputDir, WhatTheNewReportNoLongerWritesGoesAndKilledRunsLeaveNothing) {
  const fs::path dir = fresh_dir("owned");
  fs::create_directories(dir / ".report-staging-gone");  // a run killed long ago: its lock is free
  std::ofstream(dir / ".report-staging-gone" / ".lock") << "";
  std::ofstream(dir / ".report-staging-gone" / "half.png") << "x";
  fs::create_directories(dir / "plots-of-mine");  // not the report's
  std::ofstream(dir / "plots-of-mine" / "keep.png") << "mine";
  {
    reports::OutputDir o(dir.string());
    o.write("index.html", "one");
    o.write("snapshots/job1_0_grains.vtp", "old");
    o.commit();
  }
  EXPECT_FALSE(fs::exists(dir / ".report-staging-gone"));
  {
    reports::OutputDir o(dir.string());
    o.write("index.html", "two");  // this report has no snapshots
    o.commit();
  }
  EXPECT_EQ(read((dir / "index.html").string()), "two");
  EXPECT_FALSE(fs::exists(dir / "snapshots"));
  EXPECT_EQ(read((dir / "plots-of-mine" / "keep.png").string()), "mine");
  fs::remove_all(dir);
}

TEST(OutputDir, AFolderThatCannotBeWrittenIsAClearErrorAndNothingIsLeft) {
  const fs::path dir = fresh_dir("blocked");
  std::ofstream(dir / "a-file") << "x";
  try {
    reports::OutputDir o((dir / "a-file" / "report").string());
    FAIL() << "a folder under a file was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("a-file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(reports::OutputDir((dir / "a-file").string()), std::runtime_error);  // a file, not a folder
  EXPECT_THROW(reports::OutputDir("/proc/regolith-report"), std::runtime_error);
  EXPECT_EQ(read((dir / "a-file").string()), "x");
  fs::remove_all(dir);
}
