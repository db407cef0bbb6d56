// End-to-end runs of the regolith executable.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "runner/json.hpp"
#include "tests/runner/process.hpp"

namespace {

using test_process::Result;
using test_process::run;

TEST(Cli, HelpTeachesTheCommands) {
  const Result r = run("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("validate"), std::string::npos);
  EXPECT_NE(r.out.find("bench"), std::string::npos);
}

TEST(Cli, UnknownCommandFails) { EXPECT_NE(run("frobnicate").code, 0); }

TEST(Cli, BenchReportsThroughputAndIdenticalStates) {
  const Result r = run("bench --elements 3000 --threads 1,2 --shape disk --element-steps 3e6 --format json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"element_steps_per_s\":"), std::string::npos);
  EXPECT_NE(r.out.find("\"bytes_per_element\":"), std::string::npos);
  // Both thread counts end in the same state.
  const auto first = r.out.find("\"state_hash\":\"");
  const auto second = r.out.find("\"state_hash\":\"", first + 1);
  ASSERT_NE(second, std::string::npos);
  EXPECT_EQ(r.out.substr(first + 14, 16), r.out.substr(second + 14, 16));
}

TEST(Cli, BenchRunsABedGivenAsCsvTheSameOnEveryThreadCount) {
  const std::string csv = testing::TempDir() + "/cli_bench_bed.csv";
  Result r = run("bench --elements 1000 --shape disk --threads 1 --steps 10 --export-bed " + csv, true);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("bench --bed " + csv + " --threads 1,2 --steps 300 --kt-ratio 0.2857 --dt 2e-7 --format json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"shape\":\"given\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"elements\":1000,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"dt_s\":1.9999999999999999e-07"), std::string::npos) << r.out;
  const auto first = r.out.find("\"state_hash\":\"");
  const auto second = r.out.find("\"state_hash\":\"", first + 1);
  ASSERT_NE(second, std::string::npos);
  EXPECT_EQ(r.out.substr(first + 14, 16), r.out.substr(second + 14, 16));
  // A bad line is named with its number; the contact flags need --bed.
  const std::string bad = testing::TempDir() + "/cli_bench_bad.csv";
  std::FILE* f = std::fopen(bad.c_str(), "w");
  std::fputs("x,y,radius\n0.001,0.001,0.0005\n0.003,0.001\n", f);
  std::fclose(f);
  r = run("bench --bed " + bad + " --steps 10", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("cli_bench_bad.csv:3: '0.003,0.001' has 2 fields"), std::string::npos) << r.out;
  f = std::fopen(bad.c_str(), "w");
  std::fputs("# a comment\n0.001,0.001,inf\n", f);
  std::fclose(f);
  r = run("bench --bed " + bad + " --steps 10", true);
  EXPECT_NE(r.out.find("cli_bench_bad.csv:2: 'inf' is not a finite number"), std::string::npos) << r.out;
  EXPECT_NE(run("bench --kn 1e8").code, 0);
}

// `bed import` settles another code's bed (here bench's export) and saves it; --bed-csv is
// the same bed by another name, and a wheel test that needs a longer bin says so before it
// spends anything on the bed.
TEST(Cli, BedImportSettlesAGivenBedAndTheWheelChecksItsLength) {
  const std::string csv = testing::TempDir() + "/cli_import.csv", saved = testing::TempDir() + "/cli_import.bed";
  std::remove(saved.c_str());
  Result r = run("bench --elements 1000 --shape disk --threads 1 --steps 10 --export-bed " + csv, true);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("bed import " + csv + " --threads 2 --format json --out " + saved);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"grains\":1000,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"pack_steps\":0,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"settled\":true"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(saved));
  // The saved bed is what bench measures with --bed KEY.bed: its own materials and step, the
  // same bits on every thread count; the contact flags, which it does not take, are refused.
  Result b = run("bench --bed " + saved + " --threads 1,2 --steps 200 --format json");
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_NE(b.out.find("\"shape\":\"cached\""), std::string::npos) << b.out;
  EXPECT_NE(b.out.find("\"elements\":1000,"), std::string::npos) << b.out;
  const auto h1 = b.out.find("\"state_hash\":\""), h2 = b.out.find("\"state_hash\":\"", h1 + 1);
  ASSERT_NE(h2, std::string::npos);
  EXPECT_EQ(b.out.substr(h1 + 14, 16), b.out.substr(h2 + 14, 16));
  b = run("bench --bed " + saved + " --kn 1e8 --steps 10", true);
  EXPECT_NE(b.code, 0);
  EXPECT_NE(b.out.find("carries its own materials, gravity and step"), std::string::npos) << b.out;
  const std::string not_a_bed = testing::TempDir() + "/cli_not_a_bed.bed";
  std::filesystem::copy_file(csv, not_a_bed, std::filesystem::copy_options::overwrite_existing);
  b = run("bench --bed " + not_a_bed + " --steps 10", true);
  EXPECT_NE(b.code, 0);
  EXPECT_NE(b.out.find("--bed " + not_a_bed + ": not a regolith bed"), std::string::npos) << b.out;
  const auto key = [](const std::string& out) { return out.substr(out.find("\"key\":\"") + 7, 16); };
  const Result same = run("bed --bed-csv " + csv + " --threads 2 --format json");
  ASSERT_EQ(same.code, 0) << same.out;
  EXPECT_EQ(key(same.out), key(r.out));
  const Result stiffer = run("bed import " + csv + " --kn 1e8 --threads 2 --format json");
  EXPECT_NE(key(stiffer.out), key(r.out));
  r = run("wheel --bed-csv " + csv + " --lug-height 0.005 --no-bed-cache", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("--bed-csv " + csv + ": the bed is"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("this test needs 0.56 m"), std::string::npos) << r.out;
  EXPECT_NE(run("bed import", true).code, 0);
}

// A study's bed_csv: the disks of a file (here a hexagonal pile) settle as the bed of every
// job, named by the file's path relative to the study; a file that changes after the study was
// queued fails its jobs instead of running them on other disks.
TEST(Cli, AStudyRunsOnAGivenBedAndRefusesAFileChangedSinceItWasQueued) {
  const std::filesystem::path dir = testing::TempDir() + "/cli_given_study";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string csv = (dir / "pile.csv").string(), db = (dir / "given.db").string(), file = (dir / "given.toml").string();
  const auto write_pile = [&](double shift) {
    FILE* f = std::fopen(csv.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("x,y,radius\n", f);
    const double pitch = 2.02e-3;
    for (int row = 0; row < 10; ++row)
      for (int col = 0; col < 95; ++col)
        std::fprintf(f, "%.9g,%.9g,%.9g\n", pitch * (col + 0.5 * (row % 2)) + (row == 9 && col == 0 ? shift : 0.0),
                     pitch * 0.8660254 * row, (0.95 + 0.05 * ((row * 95 + col) % 3) / 2.0) * 1e-3);
    std::fclose(f);
  };
  write_pile(0);
  FILE* f = std::fopen(file.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("[study]\nname = \"given\"\nfidelity = \"draft\"\n[terrain]\nbed_csv = \"pile.csv\"\nstiffness_scale = 0.1\n"
             "[wheel]\ndiameter = 0.06\nwidth = 0.05\nlugs = 6\nlug_height = 0.008\nmass = 1.0\nspeed_scale = 3.0\n"
             "[run]\nslip = 0.3\ntravel = 0.01\nseries_points = 20\n",
             f);
  std::fclose(f);
  Result r = run("study add " + file + " --db " + db, true);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("query --db " + db + " \"SELECT json_extract(params, '$.bed_csv') FROM jobs\"");
  EXPECT_NE(r.out.find(std::filesystem::path(csv).lexically_normal().string()), std::string::npos) << r.out;  // the absolute path
  write_pile(1e-4);
  r = run("run --db " + db + " --threads 2 --max-attempts 1", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("does not hold the bed this job was queued with"), std::string::npos) << r.out;
  write_pile(0);
  ASSERT_EQ(run("job retry all --db " + db).code, 0);
  r = run("run --db " + db + " --threads 2", true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("regolith run: 1 done"), std::string::npos) << r.out;
  r = run("query --db " + db + " \"SELECT elements, dp_over_w FROM results\"");
  EXPECT_NE(r.out.find("\n950 "), std::string::npos) << r.out;  // the pile's disks
}

TEST(Json, EscapesAndNumbers) {
  runner::Json j;
  j.begin_object().field("a\"b", 1.5).field("n", 3).key("list").begin_array().value("x\n").value(true).end_array().end_object();
  EXPECT_EQ(j.str(), "{\"a\\\"b\":1.5,\"n\":3,\"list\":[\"x\\n\",true]}");
}



TEST(Cli, BedBuildsSavesAndReportsASettledBed) {
  const std::string out = testing::TempDir() + "/cli_bed.bed";
  std::remove(out.c_str());
  const Result r = run("bed --length 0.03 --depth 0.012 --shape-model disk --threads 2 --format json --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"settled\":true"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"packing_fraction\":0.8"), std::string::npos) << r.out;
  FILE* f = std::fopen(out.c_str(), "rb");
  ASSERT_NE(f, nullptr) << "no bed file written";
  std::fclose(f);
}

TEST(Cli, BedRejectsBadInputNamingIt) {
  Result r = run("bed --gsd 0.5:0,0.4:100", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("point 2"), std::string::npos) << r.out;
  r = run("bed --shapes lobe1,blob", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("unknown shape template 'blob'"), std::string::npos) << r.out;
  r = run("bed --shape-template '0.6;0/0.95/0.5'", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("inside the envelope"), std::string::npos) << r.out;
}

}  // namespace

namespace {

std::string field(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return "";
  const auto start = at + key.size() + 3;
  return json.substr(start, json.find_first_of(",}", start) - start);
}

TEST(Cli, WheelRunsEndToEndAndReusesTheCachedBed) {
  const std::string cache = testing::TempDir() + "/cli_wheel_cache";
  const std::string out = testing::TempDir() + "/cli_wheel_out";
  const std::string args = "wheel --fidelity draft --size-scale 6 --depth 0.04 --travel 0.01 --slip 0.5 --threads 2 "
                           "--format json --bed-cache " + cache;
  std::system(("rm -rf " + cache + " " + out).c_str());
  const Result first = run(args + " --out " + out);
  ASSERT_EQ(first.code, 0) << first.out;
  for (const char* f : {"/series.csv", "/summary.json", "/snapshot_0_elements.csv", "/snapshot_2_contacts.csv"}) {
    FILE* fp = std::fopen((out + f).c_str(), "rb");
    EXPECT_NE(fp, nullptr) << f;
    if (fp) std::fclose(fp);
  }
  EXPECT_EQ(field(first.out, "bed_from_cache"), "false");
  EXPECT_EQ(field(first.out, "slip"), "0.5");
  EXPECT_NE(field(first.out, "dp_over_w"), "");
  EXPECT_NE(first.out.find("\"drawbar_pull_N\":{\"mean\":"), std::string::npos);
  const Result second = run(args);
  ASSERT_EQ(second.code, 0) << second.out;
  EXPECT_EQ(field(second.out, "bed_from_cache"), "true");
  // The same bed and the same job: the same bits.
  for (const char* k : {"static_sinkage_m", "dp_over_w", "t_over_wr", "bed_key"}) EXPECT_EQ(field(first.out, k), field(second.out, k)) << k;
}

TEST(Cli, WheelRejectsBadInputNamingIt) {
  Result r = run("wheel --slip 1.5", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("slip = 1.5"), std::string::npos) << r.out;
  r = run("wheel --fidelity fine", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("unknown fidelity 'fine'"), std::string::npos) << r.out;
  // Without gravity no bed settles: refused at once with the reason, not after a settling budget.
  r = run("wheel --gravity 0 --load-gravity 1.63", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("gravity = 0 m/s^2 must be > 0: the soil is settled"), std::string::npos) << r.out;
  r = run("wheel --gravity 1.63 --bed-gravity 0", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("a bed settles under its own weight"), std::string::npos) << r.out;
}

}  // namespace

namespace {

TEST(Cli, BiaxialRunsTwoPressuresAndFitsTheEnvelope) {
  const std::string out = testing::TempDir() + "/cli_biaxial";
  const Result r = run("biaxial --sigma3 13e3,26e3 --width 0.0196 --height 0.04 --size-scale 4 --platen-kn 5e7 "
                       "--inertial-number 1e-2 --max-strain 0.06 --no-bed-cache --threads 2 --format json --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"sigma3_Pa\":13000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"sigma3_Pa\":26000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"mohr_coulomb\":{\"cohesion_Pa\":"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"inertial_number\":0.01"), std::string::npos) << r.out;
  FILE* f = std::fopen((out + "/series_26000.csv").c_str(), "rb");
  ASSERT_NE(f, nullptr) << "no series written";
  std::fclose(f);
}

TEST(Cli, BiaxialRejectsBadInputNamingIt) {
  Result r = run("biaxial --sigma3 26e3,-5", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("--sigma3: -5 Pa must be > 0"), std::string::npos) << r.out;
  r = run("biaxial --inertial-number 0.5", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("inertial_number = 0.5"), std::string::npos) << r.out;
  r = run("biaxial --bond-stiffness 0", true);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("bond stiffness"), std::string::npos) << r.out;
}

}  // namespace

namespace {

TEST(Cli, CalibrateQueuesItsTestsFindsTheFrictionForATargetAndReusesThemWhenAskedAgain) {
  const std::string dir = testing::TempDir() + "/cli_calibrate";
  std::filesystem::create_directories(dir);
  const std::string file = dir + "/tiny.toml", db = dir + "/cal.db";
  std::remove(db.c_str());
  // The tiny calibration: two pressures, two frictions, a target angle and more [search] keys.
  const auto write = [&](double target, const std::string& search) {
    FILE* f = std::fopen(file.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(("[calibration]\nname = \"tiny\"\nsigma3 = [10e3, 50e3]\nwidth = 0.0196\nheight = 0.04\ninertial_number = 1e-2\n"
                "max_strain = 0.06\nplaten_kn = 5e7\n[targets]\nfriction_angle = " + std::to_string(target) +
                "\n[search]\nfriction = [0.1, 0.5]\n" + search)
                   .c_str(),
               f);
    std::fclose(f);
  };
  write(70.0, "");
  // The design's four tests go into the store's queue, and a runner does them as it does a
  // study's wheel tests. (The target is not part of a test's key.)
  const Result queued = run("calibrate " + file + " --db " + db + " --queue --format json");
  ASSERT_EQ(queued.code, 0) << queued.out;
  EXPECT_NE(queued.out.find("\"study\":\"calibration.tiny\",\"queued\":4,\"tests_reused\":0"), std::string::npos) << queued.out;
  const Result worker = run("run --db " + db + " --study calibration.tiny --threads 2", true);
  ASSERT_EQ(worker.code, 0) << worker.out;
  EXPECT_NE(worker.out.find("regolith run: 4 done, 0 failed attempts"), std::string::npos) << worker.out;
  const Result wheel_only = run("fit calibration.tiny --db " + db, true);
  EXPECT_NE(wheel_only.code, 0);
  EXPECT_NE(wheel_only.out.find("not a wheel test"), std::string::npos) << wheel_only.out;
  // A target the design cannot reach is refused, with the design's tests (reused) reported:
  // it fits and runs nothing. The angle grows with the friction.
  const Result far = run("calibrate " + file + " --db " + db + " --format json", true);
  EXPECT_NE(far.code, 0);
  EXPECT_NE(far.out.find("friction_angle 70 deg lies outside what the design reaches"), std::string::npos) << far.out;
  EXPECT_NE(far.out.find("\"tests_run\":0,\"tests_reused\":4"), std::string::npos) << far.out;
  const auto design = far.out.find("\"design\":");
  ASSERT_NE(design, std::string::npos) << far.out;
  const std::string key = "\"friction_angle_deg\":";
  const auto at_lo = far.out.find(key, design), at_hi = far.out.find(key, at_lo + 1);
  ASSERT_NE(at_hi, std::string::npos) << far.out;
  const double lo = std::stod(far.out.substr(at_lo + key.size())), hi = std::stod(far.out.substr(at_hi + key.size()));
  EXPECT_LT(lo + 2, hi) << far.out;
  // A target between the two angles (midway: samples this small read angles several degrees
  // apart from one set of last bits to another). The calibration takes the runner's four and
  // runs only the verification's two.
  const double target = 0.5 * (lo + hi);
  write(target, "");
  const Result r = run("calibrate " + file + " --db " + db + " --format json --threads 2");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"tests_run\":2,\"tests_reused\":4"), std::string::npos) << r.out;
  // The proposal lies between the design's frictions, where the surface meets the target.
  const auto at = r.out.find("\"proposed\":{\"friction\":");
  ASSERT_NE(at, std::string::npos) << r.out;
  const double mu = std::stod(r.out.substr(at + 23));
  EXPECT_GT(mu, 0.1);
  EXPECT_LT(mu, 0.5);
  const Result again = run("calibrate " + file + " --db " + db + " --format json");
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("\"tests_run\":0,\"tests_reused\":6"), std::string::npos) << again.out;
  // Shape sets are a factor too: the default set's four design tests are reused, the second
  // set's four are new, and the surface has an offset for the second set. The proposal takes
  // the first set that reaches the target (this one did above), and its verification is new.
  write(target, "shapes = [[\"lobe1\", \"lobe2\", \"lobe3\", \"lobe4\"], [\"lobe4\"]]\n");
  const Result sets = run("calibrate " + file + " --db " + db + " --format json");
  ASSERT_EQ(sets.code, 0) << sets.out;
  EXPECT_NE(sets.out.find("\"tests_run\":6,\"tests_reused\":4"), std::string::npos) << sets.out;
  EXPECT_NE(sets.out.find("\"terms\":[\"1\",\"mu\",\"shapes=lobe4\"]"), std::string::npos) << sets.out;
  EXPECT_NE(sets.out.find("\"rolling_friction\":0,\"shapes\":\"lobe4\""), std::string::npos) << sets.out;
  EXPECT_NE(sets.out.find("\"proposed\":{\"friction\":"), std::string::npos) << sets.out;
  const std::string proposed = sets.out.substr(sets.out.find("\"proposed\":"));
  EXPECT_NE(proposed.find("\"shapes\":\"lobe1+lobe2+lobe3+lobe4\""), std::string::npos) << proposed;
  // The refusal in words, with the design listed.
  write(70.0, "");
  const Result words = run("calibrate " + file + " --db " + db, true);
  EXPECT_NE(words.code, 0);
  EXPECT_NE(words.out.find("friction_angle 70 deg lies outside what the design reaches"), std::string::npos) << words.out;
  EXPECT_NE(words.out.find("design (Mohr-Coulomb"), std::string::npos) << words.out;
}

TEST(Cli, CalibrateRejectsBadFilesNamingTheKey) {
  const std::string dir = testing::TempDir() + "/cli_calibrate_bad";
  std::filesystem::create_directories(dir);
  const auto check = [&](const std::string& text, const std::string& expect) {
    const std::string file = dir + "/bad.toml";
    FILE* f = std::fopen(file.c_str(), "w");
    std::fputs(text.c_str(), f);
    std::fclose(f);
    const Result r = run("calibrate " + file + " --db " + dir + "/bad.db", true);
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.out.find(expect), std::string::npos) << r.out;
  };
  check("[calibration]\nname = \"x\"\nsigma3 = [1e4, 2e4]\n[targets]\nfriction_angle = 30\n[search]\nfricton = [0.1, 0.5]\n",
        "unknown key 'fricton' in [search]");
  check("[calibration]\nname = \"x\"\nsigma3 = [1e4, 2e4]\n[targets]\nfriction_angle = 30\n[search]\nfriction = [0.3]\n",
        "search.friction needs two or more values");
  check("[calibration]\nname = \"x\"\nsigma3 = [1e4]\n[targets]\nfriction_angle = 30\n", "two or more confining pressures");
  check("[calibration]\nname = \"x\"\n[targets]\ncohesion = 280\n", "targets.friction_angle is required");
  const std::string head = "[calibration]\nname = \"x\"\nsigma3 = [1e4, 2e4]\n";
  check(head + "[targets]\nfriction_angle = 30\n[search]\nfriction = [0.1, 0.5]\nshapes = [[\"lobe9\"]]\n",
        "search.shapes: unknown shape template 'lobe9' (built-in: disk, lobe1, lobe2, lobe3, lobe4)");
  check(head + "[targets]\nfriction_angle = 30\n[search]\nfriction = [0.1, 0.5]\nshapes = [\"lobe1\"]\n",
        "search.shapes must be a list of shape sets");
  check(head + "[targets]\nfriction_angle = 30\n[search]\nfriction = [0.1, 0.5]\nshapes = [[\"lobe1\", \"lobe2\"], [\"lobe2\", \"lobe1\"]]\n",
        "the set lobe2+lobe1 is listed twice");
  check("[calibration]\nname = \"x\"\nsigma3 = [1e4, 2e4]\nshape_model = \"disk\"\n[targets]\nfriction_angle = 30\n[search]\n"
        "friction = [0.1, 0.5]\nshapes = [[\"lobe1\"]]\n",
        "search.shapes is for shape_model = \"clump\"");
}

}  // namespace
