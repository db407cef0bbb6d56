// Fuzz target: the study-file parser and validator. Any input must either parse to a study
// or be refused with a StudyError; a crash, a sanitizer report, a hang or another exception
// is a bug. Built with libFuzzer (tests/faults/campaign.sh fuzz) and, for the inputs kept
// under tests/faults/corpus/study, replayed by the test suite.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "runner/study.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    // A small job limit: expanding 100000 valid jobs takes seconds, and the expansion is
    // the same code for the thousandth job as for the first.
    const runner::Study s = runner::parse_study(text, "fuzz.toml", 1000);
    // What was accepted must be whole: a name, and jobs with identities and costs.
    if (s.name.empty() || s.jobs.empty()) std::abort();
    for (const runner::StudyJob& j : s.jobs)
      if (j.identity.size() != 32 || !(j.cost >= 0)) std::abort();
  } catch (const runner::StudyError&) {
  }
  return 0;
}
