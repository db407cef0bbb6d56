// Study files: expansion of sweeps, job identity, and the messages for bad files.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "runner/biaxial_job.hpp"
#include "runner/calibrate.hpp"
#include "runner/study.hpp"

namespace runner {
namespace {

const std::string kBase = R"(
[study]
name = "t"
[terrain]
depth = 0.05
[run]
travel = 0.01
)";

std::string error_of(const std::string& text) {
  try {
    parse_study(text, "s.toml");
  } catch (const StudyError& e) {
    return e.what();
  }
  return "";
}

TEST(Study, SweepAboveTheJobLimitIsRefusedWithItsCount) {
  const std::string sweep = kBase + "[sweep]\nslip = [0.1, 0.2, 0.3]\ngravity = [9.81, 1.63, 3.71]\n";
  EXPECT_EQ(parse_study(sweep, "s.toml", 9).jobs.size(), 9u);
  try {
    parse_study(sweep, "s.toml", 8);
    ADD_FAILURE() << "a sweep of 9 jobs passed a limit of 8";
  } catch (const StudyError& e) {
    EXPECT_NE(std::string(e.what()).find("expands to 9 jobs, more than the limit of 8"), std::string::npos) << e.what();
  }
  // Counted without overflow: 10 axes of 100 values is 1e20 jobs.
  std::string huge = kBase + "[sweep]\n";
  const std::pair<const char*, double> axes[] = {{"slip", 0.005}, {"gravity", 0.05}, {"friction", 0.01}, {"damping", 0.005},
                                                 {"density", 2000},  {"charge_scale", 0.01}, {"seed", 1}, {"kn", 1e7},
                                                 {"ks", 1e7},        {"wall_friction", 0.01}};
  for (const auto& [key, step] : axes) {
    huge += std::string(key) + " = [";
    for (int v = 1; v <= 100; ++v) {
      char b[32];
      std::snprintf(b, sizeof b, step == 1 ? "%.0f" : "%.6g", std::string(key) == "density" ? step + v : step * v);
      huge += (v > 1 ? ", " : "") + std::string(b);
    }
    huge += "]\n";
  }
  EXPECT_NE(error_of(huge).find("expands to 1e+20 jobs"), std::string::npos) << error_of(huge);
  EXPECT_NE(error_of(std::string(kMaxStudyBytes + 1, '#')).find("may hold at most"), std::string::npos);
}

TEST(Study, SweepIsTheProductWithZippedGroupsAndReplicates) {
  const Study one = parse_study(kBase, "s.toml");
  EXPECT_EQ(one.name, "t");
  EXPECT_EQ(one.jobs.size(), 1u);
  const Study cross = parse_study(kBase + "[sweep]\nslip = [0.1, 0.2, 0.3]\ngravity = [9.81, 1.63]\n", "s.toml");
  EXPECT_EQ(cross.jobs.size(), 6u);
  const Study zipped = parse_study(
      kBase + "[sweep]\nslip = [0.1, 0.2, 0.3]\ngravity = [9.81, 1.63]\ncharge_scale = [0, 1]\nzip = [[\"gravity\", \"charge_scale\"]]\n",
      "s.toml");
  EXPECT_EQ(zipped.jobs.size(), 6u);
  const Study reps = parse_study(kBase + "[sweep]\nslip = [0.1, 0.2]\nreplicates = 3\n", "s.toml");
  ASSERT_EQ(reps.jobs.size(), 6u);
  std::set<std::string> ids;
  for (const StudyJob& j : reps.jobs) ids.insert(j.identity);
  EXPECT_EQ(ids.size(), 6u);
  EXPECT_NE(reps.jobs[0].label.find("seed=1"), std::string::npos) << reps.jobs[0].label;
  EXPECT_NE(reps.jobs[2].label.find("seed=3"), std::string::npos) << reps.jobs[2].label;
}

TEST(Study, IdentityFollowsThePhysicsNotTheSpelling) {
  const Study a = parse_study(kBase + "[environment]\ngravity = 1.63\n", "a.toml");
  // A comment, another order of sections, an integer written for a number, the name and the
  // description change nothing that runs; the default written out is the default.
  const Study b = parse_study(
      "# moon\n[run]\ntravel = 0.01\n[environment]\ngravity = 1.63\nload_gravity = 1.63\n[terrain]\ndepth = 0.05\n[study]\n"
      "name = \"other\"\ndescription = \"x\"\n[wheel]\nrpm = 5\n",
      "b.toml");
  ASSERT_EQ(a.jobs.size(), 1u);
  EXPECT_EQ(a.jobs[0].identity, b.jobs[0].identity);
  EXPECT_EQ(a.jobs[0].identity.size(), 32u);
  // Settings that cannot change what runs: braking at a driving slip, Coulomb without charge.
  const Study e = parse_study(
      "[study]\nname = \"t\"\n[terrain]\ndepth = 0.05\n[run]\ntravel = 0.01\nbraking = true\nslip = 0.2\n[environment]\n"
      "gravity = 1.63\ncoulomb = true\ndebye_length = 3.0\n",
      "e.toml");
  EXPECT_EQ(a.jobs[0].identity, e.jobs[0].identity);
  const Study c = parse_study(kBase + "[environment]\ngravity = 1.62\n", "c.toml");
  EXPECT_NE(a.jobs[0].identity, c.jobs[0].identity);
  // The draft preset's value written out is the preset's value.
  const Study d = parse_study("[study]\nname = \"t\"\n[terrain]\ndepth = 0.05\nsize_scale = 4.0\n[run]\ntravel = 0.01\n", "d.toml");
  EXPECT_EQ(parse_study(kBase, "e.toml").jobs[0].identity, d.jobs[0].identity);
}

TEST(Study, CanonicalParametersRoundTrip) {
  const Study s = parse_study(
      "[study]\nname = \"t\"\n[terrain]\nshapes = [\"lobe1\", \"lobe3\"]\n[run]\nsnapshots = [0.25, 1]\ntravel = 0.01\n", "s.toml");
  const std::string& p = s.jobs[0].params;
  EXPECT_EQ(canonical_params(inputs_from_params(p)), p);
  EXPECT_NE(p.find("\"shapes\":[\"lobe1\",\"lobe3\"]"), std::string::npos) << p;
  EXPECT_NE(p.find("\"snapshots\":[0.25,1]"), std::string::npos) << p;
  EXPECT_NE(p.find("\"load_gravity\":9.81"), std::string::npos) << p;  // resolved, not left to the reader
  EXPECT_THROW(inputs_from_params("{\"slip\":0.2}"), std::invalid_argument);
}

TEST(Study, BiaxialJobParametersRoundTripAndNameTheirTest) {
  BiaxialJob j;
  j.test.sigma3 = 13e3;
  j.test.inertial_number = 2.5e-3;
  j.bed.friction = 0.3;
  j.bed.ks = 2.5e7;
  j.bed.shapes = {"lobe2", "lobe4"};
  j.bed.seed = 7;
  const std::string p = canonical_params(j);
  EXPECT_TRUE(is_biaxial_params(p));
  EXPECT_NE(p.find("\"bed.shapes\":[\"lobe2\",\"lobe4\"]"), std::string::npos) << p;
  const BiaxialJob back = biaxial_job_from_params(p);
  EXPECT_EQ(canonical_params(back), p);
  EXPECT_EQ(resolve(back).key, resolve(j).key);  // the same test, bit for bit
  EXPECT_EQ(job_identity(back), job_identity(j));
  BiaxialJob other = j;
  other.test.sigma3 = 26e3;
  EXPECT_NE(job_identity(other), job_identity(j));
  EXPECT_NE(resolve(other).key, resolve(j).key);
  // A wheel job's reader says what the job is; damaged parameters are refused by name.
  try {
    inputs_from_params(p);
    ADD_FAILURE() << "a biaxial job read as a wheel job";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not a wheel test"), std::string::npos) << e.what();
  }
  std::string missing = p;
  missing.erase(missing.find("\"bed.seed\":7,"), 13);
  EXPECT_THROW(biaxial_job_from_params(missing), std::invalid_argument);
  std::string extra = p;
  extra.insert(1, "\"bed.colour\":1,");
  EXPECT_THROW(biaxial_job_from_params(extra), std::invalid_argument);
  EXPECT_THROW(biaxial_job_from_params(p.substr(0, p.size() - 1)), std::invalid_argument);
}

TEST(Study, KeysAddedLaterLeaveEarlierIdentitiesAlone) {
  // The first job of studies/tiny.toml as identified before bed_length, density_scale and
  // skin existed: at their neutral values they stay out of the identity.
  const Study tiny = load_study(REGOLITH_SOURCE_DIR "/studies/tiny.toml");
  EXPECT_EQ(tiny.jobs[0].identity, "c1c2801b2ff5e8cf340f345cf1fcbe6f");
  for (const char* k : {"bed_length", "density_scale", "skin"}) EXPECT_EQ(tiny.jobs[0].params.find(k), std::string::npos) << k;
  const std::string base = "[study]\nname = \"t\"\n[run]\ntravel = 0.01\n";
  const Study scaled = parse_study(base + "density_scale = 4\nskin = 0.001\n[terrain]\nbed_length = 0.9\n", "s.toml");
  const std::string& p = scaled.jobs[0].params;
  EXPECT_NE(p.find("\"density_scale\":4"), std::string::npos) << p;
  EXPECT_NE(p.find("\"bed_length\":0.9"), std::string::npos) << p;
  EXPECT_EQ(canonical_params(inputs_from_params(p)), p);
  EXPECT_NE(scaled.jobs[0].identity, parse_study(base, "s.toml").jobs[0].identity);
  // The paper preset sets the seed's 1.0 m bin.
  const Study paper = parse_study("[study]\nname = \"t\"\nfidelity = \"paper\"\n", "s.toml");
  EXPECT_NE(paper.jobs[0].params.find("\"bed_length\":1,"), std::string::npos) << paper.jobs[0].params;
  EXPECT_NE(paper.jobs[0].params.find("\"travel\":0.1019"), std::string::npos) << paper.jobs[0].params;
}

TEST(Study, ABedShorterThanTheTestNeedsIsRefusedWithTheLengthItNeeds) {
  const std::string e = error_of("[study]\nname = \"t\"\n[terrain]\nbed_length = 0.2\n");
  EXPECT_NE(e.find("bed_length = 0.2 m is shorter than the test needs: 0.64 m"), std::string::npos) << e;
  EXPECT_NE(error_of("[study]\nname = \"t\"\n[run]\ndensity_scale = 0.5\n").find("allowed 1 <= density_scale"), std::string::npos);
}

TEST(Study, BadFilesNameTheKeyTheValueAndWhatIsAllowed) {
  std::string e = error_of("[study]\nname = \"t\"\n[terrain]\ndeph = 0.05\n");
  EXPECT_NE(e.find("s.toml:4"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'deph' in [terrain]; did you mean 'depth'?"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[terrain]\ngravity = 1.63\n");
  EXPECT_NE(e.find("'gravity' belongs in the [environment] section"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[enviroment]\ngravity = 1.63\n");
  EXPECT_NE(e.find("did you mean 'environment'"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[run]\nslip = 1.5\n");
  EXPECT_NE(e.find("run.slip = 1.5 is out of range: allowed -1 <= slip <= 1"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[run]\nslip = -0.2\n");
  EXPECT_NE(e.find("braking = true"), std::string::npos) << e;
  EXPECT_EQ(error_of("[study]\nname = \"t\"\n[run]\nslip = -0.2\nbraking = true\n"), "");
  e = error_of("[study]\nname = \"t\"\n[run]\ndt_safety = 1.5\n");
  EXPECT_NE(e.find("dt_safety = 1.5 is out of range"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[terrain]\ndepth = 0.02\n");
  EXPECT_NE(e.find("not deeper than lug_height"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[wheel]\ngeometry = \"round\"\n");
  EXPECT_NE(e.find("allowed: exact, clump"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[sweep]\nslip = [0.1, 1.1]\n");
  EXPECT_NE(e.find("sweep.slip = 1.1 is out of range"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[sweep]\nslip = [0.1]\ngravity = [1, 2]\nzip = [[\"slip\", \"gravity\"]]\n");
  EXPECT_NE(e.find("'gravity' has 2 values but 'slip' has 1"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[run]\nslip = 0.1\n[sweep]\nslip = [0.2]\n");
  EXPECT_NE(e.find("set in [run] and swept"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[run]\nslip = \"high\"\n");
  EXPECT_NE(e.find("run.slip must be a number"), std::string::npos) << e;
  e = error_of("[study]\nname = \"t\"\n[run\nslip = 0.1\n");
  EXPECT_NE(e.find("TOML syntax"), std::string::npos) << e;
  e = error_of("[terrain]\ndepth = 0.05\n");
  EXPECT_NE(e.find("[study] section with a name is required"), std::string::npos) << e;
}

// Every study shipped in studies/ loads, with the job counts its comments promise.
TEST(Study, TheShippedStudiesLoad) {
  const std::map<std::string, std::size_t> jobs{
      {"tiny", 6}, {"earth_vs_moon", 8}, {"earth_vs_moon_22", 22}, {"earth_vs_moon_full", 33}};
  int seen = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(REGOLITH_SOURCE_DIR) + "/studies")) {
    if (e.path().extension() != ".toml") continue;
    if (e.path().stem().string().starts_with("calibrate_")) {  // a calibration file, not a study
      const CalibrationSpec c = load_calibration(e.path().string());
      EXPECT_EQ(c.name, e.path().stem().string()) << "a calibration's name is its file's";
      continue;
    }
    const Study s = load_study(e.path().string());
    EXPECT_FALSE(s.jobs.empty()) << e.path();
    EXPECT_EQ(s.name, e.path().stem().string()) << "a study's name is its file's";
    if (jobs.count(s.name)) {
      EXPECT_EQ(s.jobs.size(), jobs.at(s.name)) << s.name;
      ++seen;
    }
  }
  EXPECT_EQ(seen, 4);
}

}  // namespace
}  // namespace runner
