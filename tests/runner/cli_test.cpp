// End-to-end runs of the regolith executable.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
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
