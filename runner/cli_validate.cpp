// `regolith validate`: the engine's validation scenes against their closed forms.
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "dem/scenes/validation.hpp"
#include "runner/cli.hpp"
#include "runner/json.hpp"
#include "runner/tbb_executor.hpp"

namespace runner {
namespace {

struct ValidateOptions {
  std::string format = "table";
  int threads = 1;
};

void run_validate(const ValidateOptions& opt) {
  TbbExecutor ex(opt.threads);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<dem::scenes::Check> checks = dem::scenes::validate_all(&ex);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int failed = 0;
  for (const auto& c : checks) failed += !c.pass();
  if (opt.format == "json") {
    Json j;
    j.begin_object().key("checks").begin_array();
    for (const auto& c : checks) {
      j.begin_object()
          .field("scene", c.scene)
          .field("quantity", c.quantity)
          .field("unit", c.unit)
          .field("measured", c.measured)
          .field("expected", c.expected)
          .field("tolerance", c.tolerance)
          .field("pass", c.pass())
          .field("note", c.note)
          .end_object();
    }
    j.end_array().field("failed", failed).field("seconds", seconds).end_object();
    std::printf("%s\n", j.str().c_str());
  } else {
    std::printf("%-38s %-26s %13s %13s %11s  %-4s  %s\n", "scene", "quantity", "measured", "expected", "tolerance",
                "", "note");
    for (const auto& c : checks)
      std::printf("%-38s %-26s %13.6g %13.6g %11.3g  %-4s  %s\n", c.scene.c_str(),
                  (c.quantity + (c.unit == "-" ? "" : " [" + c.unit + "]")).c_str(), c.measured, c.expected,
                  c.tolerance, c.pass() ? "pass" : "FAIL", c.note.c_str());
    std::printf("\n%zu checks, %d failed, %.1f s\n", checks.size(), failed, seconds);
  }
  g_exit_code = failed ? 1 : 0;
}

}  // namespace

void add_validate_command(CLI::App& app) {
  auto opt = std::make_shared<ValidateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "validate",
      "Run the engine's validation scenes and compare each with its closed form:\n"
      "  1 normal impact of two disks and of a disk on a wall (restitution, contact time) for\n"
      "    damping ratios 0, 0.1, 0.3, 0.7, against the no-tension linear spring-dashpot;\n"
      "  2 energy drift of an undamped gas of 500 disks; momentum of an isolated cluster;\n"
      "  3 a 3-disk clump on an incline (sticks below tan a = mu, slides at g(sin a - mu cos a));\n"
      "  4 a disk rolling without slip (a = 2/3 g sin a; 5/7 with sphere masses);\n"
      "  5 union area and inertia of a two-disk clump;\n"
      "  7 a pile of 2,000 polydisperse disks settling to a dense packing.\n"
      "Exit code 1 if any check fails. Takes about a minute.");
  cmd->add_option("--format", opt->format, "table or json")->check(CLI::IsMember({"table", "json"}));
  cmd->add_option("--threads", opt->threads, "threads for the larger scenes (results do not depend on it)")
      ->check(CLI::Range(1, 256));
  cmd->callback([opt] { run_validate(*opt); });
}

}  // namespace runner
