// One biaxial test as a job of the store's queue: its parameters (the test and the grains
// its sample is made of) as canonical flat JSON with "kind": "biaxial", the identity that
// names it, and its resolution into the engine's specs. regolith calibrate queues these and
// `regolith run` does them, so that any number of runners share a calibration's tests.
#pragma once

#include <string>

#include "db/store.hpp"
#include "dem/scenes/biaxial.hpp"
#include "runner/scene_options.hpp"

namespace runner {

struct BiaxialJob {
  dem::scenes::BiaxialSpec test;
  BedOptions bed;              // length and depth come from the test's width and height
  double sample_gravity = 9.81;  // the sample settles in its mould under this, m/s^2
};

struct BiaxialSetup {
  dem::scenes::BiaxialSpec test;
  dem::scenes::BedSpec sample;  // the sample's bed spec (biaxial_sample_spec)
  std::string key, spec;        // biaxial_key and biaxial_canonical: the store's biaxial_tests row
};

// Throws std::invalid_argument naming the field and what it allows.
BiaxialSetup resolve(const BiaxialJob& job);

// Canonical flat JSON (sorted keys, "kind": "biaxial" among them) and back. A bed with
// user templates or a given bed CSV cannot be queued (std::invalid_argument).
std::string canonical_params(const BiaxialJob& job);
BiaxialJob biaxial_job_from_params(const std::string& canonical);
// True for parameters that canonical_params(BiaxialJob) wrote.
bool is_biaxial_params(const std::string& canonical);
// The identity of the job: the hash of its parameters and of everything that shapes the test.
std::string job_identity(const BiaxialJob& job);

// The biaxial_tests row of a finished test.
db::BiaxialRow biaxial_row(const dem::scenes::BiaxialResult& r, const BiaxialSetup& setup, double seconds);

}  // namespace runner
