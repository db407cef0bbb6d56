// `regolith run`: works through the store's pending jobs on all cores. Each job slot claims
// a job atomically (so any number of runner processes share one store), builds or loads its
// bed, runs the wheel test (or a calibration's biaxial test) in its own oneTBB arena,
// checkpoints it at intervals, and writes everything it measured in one transaction.
// SIGINT/SIGTERM checkpoint the running jobs and put them back in the queue; a job resumed
// from a checkpoint ends with the same bits.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <tbb/global_control.h>

#include "db/store.hpp"
#include "dem/scenes/bed.hpp"
#include "dem/scenes/biaxial.hpp"
#include "dem/scenes/wheel.hpp"
#include "dem/world.hpp"
#include "runner/biaxial_job.hpp"
#include "runner/cli.hpp"
#include "runner/commands.hpp"
#include "runner/study.hpp"
#include "runner/tbb_executor.hpp"
#include "runner/wheel_job.hpp"

namespace runner {
namespace {

using clock_type = std::chrono::steady_clock;
constexpr int kHeartbeatSeconds = 5;

std::atomic<int> g_stop{0};  // lock-free, so the handler may set it
static_assert(std::atomic<int>::is_always_lock_free);
extern "C" void on_signal(int) { g_stop.store(1); }

struct Stopped {};  // thrown out of long work when a signal asks the runner to stop

// What the display shows of one job slot.
struct SlotView {
  bool busy = false;
  std::string label, phase;
  double progress = 0, rate = 0, cost = 0;
  int threads = 0;
};

struct Shared {
  const RunOptions* opt = nullptr;
  std::string worker;
  std::mutex m;
  std::vector<SlotView> slots;
  int threads_in_use = 0, claimed = 0, done = 0, failed = 0, stopped = 0;
  int from_rest = 0;  // jobs that drove from a stored wheel at rest
  double store_seconds = 0, job_seconds = 0;
  std::vector<std::string> messages;  // failures, to print above the live lines
  // Set when the store cannot take writes (full, read-only, locked past the busy timeout):
  // every slot stops as on a signal, and the runner exits with this reason.
  std::atomic<bool> halt{false};
  std::string halt_reason;
  // Beds being built in this process, so two jobs of one setting build it once.
  std::map<std::string, std::shared_future<std::shared_ptr<const dem::scenes::Bed>>> beds;
  std::map<std::string, int> reserved;  // beds a slot (the value) has claimed a job for and not started yet
};

class Timer {
 public:
  explicit Timer(double& sink) : sink_(sink), t0_(clock_type::now()) {}
  ~Timer() { sink_ += std::chrono::duration<double>(clock_type::now() - t0_).count(); }

 private:
  double& sink_;
  clock_type::time_point t0_;
};

// Columns interleaved per row as little-endian bytes (x0 y0 r0 x1 y1 r1 ...), as the snapshot blobs hold them.
template <class T>
std::vector<std::uint8_t> interleave(std::initializer_list<const std::vector<T>*> cols) {
  const std::size_t n = (*cols.begin())->size();
  std::vector<std::uint8_t> out(n * cols.size() * sizeof(T));
  std::size_t at = 0;
  for (std::size_t e = 0; e < n; ++e)
    for (const auto* c : cols) {
      std::memcpy(out.data() + at, &(*c)[e], sizeof(T));
      at += sizeof(T);
    }
  return out;
}

// A wheel job's parameters without what only its drive reads (slip, window, series,
// snapshots): the same for every slip of a setting, and so for its wheel at rest.
std::string at_rest_params(WheelInputs in) {
  const WheelInputs defaults;
  in.test.slip = defaults.test.slip;
  in.braking = false;
  in.test.window = defaults.test.window;
  in.test.series_points = defaults.test.series_points;
  in.test.snapshots = defaults.test.snapshots;
  return canonical_params(in);
}

std::string engine_version() { return "regolith 0.1.0, physics " + std::to_string(dem::kPhysicsVersion); }

db::ResultRow result_row(const dem::scenes::WheelResult& r, const WheelSetup& setup, const std::string& bed_key, double bed_seconds,
                         double wall, double rate) {
  db::ResultRow row;
  auto& n = row.numbers;
  n = {{"load_N", r.load},
       {"static_sinkage_m", r.static_sinkage},
       {"static_lug_sinkage_m", r.static_lug_sinkage},
       {"static_vertical_N", r.static_vertical},
       {"surface_y_m", r.surface_y}};
  const std::pair<const char*, const dem::scenes::SteadyStats*> stats[] = {
      {"drawbar_pull_N", &r.drawbar_pull}, {"torque_Nm", &r.torque}, {"torque_paper_Nm", &r.torque_paper},
      {"vertical_N", &r.vertical},         {"sinkage_m", &r.sinkage}, {"lug_sinkage_m", &r.lug_sinkage}};
  for (const auto& [name, s] : stats) {
    n.emplace_back(std::string(name) + "_mean", s->mean);
    n.emplace_back(std::string(name) + "_sd", s->sd);
    n.emplace_back(std::string(name) + "_se", s->se);
  }
  n.insert(n.end(), {{"window_samples", static_cast<double>(r.drawbar_pull.samples)},
                     {"dp_over_w", r.dp_over_w},
                     {"t_over_wr", r.t_over_wr},
                     {"actual_slip", r.slip},
                     {"rim_speed_m_s", r.rim_speed},
                     {"forward_speed_m_s", r.forward_speed},
                     {"charge_ratio_max", r.charge_ratio_max},
                     {"charge_ratio_mean", r.charge_ratio_mean},
                     {"drive_work_J", r.drive_work},
                     {"drive_dissipated_J", r.drive_dissipated},
                     {"drive_energy_balance", r.drive_energy_balance},
                     {"inertial_number", r.inertial_number},
                     {"overlap_mean_ratio", r.overlap_mean},
                     {"overlap_max_ratio", r.overlap_max},
                     {"memory_bytes", static_cast<double>(r.memory_bytes)},
                     {"frozen_share", r.frozen_share},
                     {"charge_ratio_estimate", setup.charge_ratio_estimate},
                     {"electrostatics_skipped", setup.electrostatics_skipped ? 1.0 : 0.0},
                     {"gravity_m_s2", r.gravity},
                     {"dt_s", r.dt},
                     {"elements", static_cast<double>(r.elements)},
                     {"resettle_steps", static_cast<double>(r.resettle_steps)},
                     {"lower_steps", static_cast<double>(r.lower_steps)},
                     {"sink_steps", static_cast<double>(r.sink_steps)},
                     {"drive_steps", static_cast<double>(r.drive_steps)},
                     {"bed_seconds", bed_seconds},
                     {"wall_seconds", wall},
                     {"element_steps_per_s", rate}});
  row.texts = {{"bed_key", bed_key},
               {"engine_version", engine_version()}};
  return row;
}

class Slot {
 public:
  Slot(Shared& sh, int index) : sh_(sh), index_(index), store_(db::Store::open(sh.opt->db, false)) {
    if (sh.opt->max_store_mb > 0) store_.connection().limit_size(static_cast<std::int64_t>(sh.opt->max_store_mb * 1e6));
  }

  void loop() {
    while (!stopping()) {
      {
        std::lock_guard lock(sh_.m);
        if (sh_.opt->max_jobs > 0 && sh_.claimed >= sh_.opt->max_jobs) break;
        ++sh_.claimed;  // reserved; given back below when there is nothing to claim
      }
      // The store is not touched under the lock: a busy store would stall every slot's
      // progress and the heartbeat.
      std::optional<db::Claim> c;
      int pending = 1;
      try {
        Timer t(store_seconds_);
        c = claim_preferring_ready_beds();
        if (c)
          for (const auto& k : store_.counts(sh_.opt->study)) pending += k.status == "pending" ? k.jobs : 0;
      } catch (const db::Error& e) {
        // The slot stops either way; so does the runner, saying why, with a non-zero exit.
        note(std::string("could not claim a job: ") + e.what());
        halt(e);
      }
      int threads = 1;
      {
        std::lock_guard lock(sh_.m);
        if (!c) {
          --sh_.claimed;
          break;
        }
        // Spare threads go inside the engine when fewer jobs than slots remain.
        int idle = 0;
        for (const SlotView& v : sh_.slots) idle += v.busy ? 0 : 1;
        const int free = static_cast<int>(sh_.slots.size()) - sh_.threads_in_use;
        threads = std::max(1, free / std::max(1, std::min(pending, idle)));
        sh_.threads_in_use += threads;
        SlotView& v = sh_.slots[static_cast<std::size_t>(index_)];
        v = SlotView{true, c->label.empty() ? "job " + std::to_string(c->id) : c->label, "start", 0, 0, 0, threads};
      }
      run_job(*c, threads);
      drop_reservation();
      std::lock_guard lock(sh_.m);
      sh_.threads_in_use -= threads;
      sh_.slots[static_cast<std::size_t>(index_)].busy = false;
    }
    std::lock_guard lock(sh_.m);
    sh_.store_seconds += store_seconds_;
  }

 private:
  // A job whose bed another slot of this process is building (or has claimed a job to build)
  // would only wait for it: such jobs go back to the queue while a job of another bed (or
  // one without a wait) is there to take. When every pending job waits on a bed, one is
  // taken anyway and waits with it.
  std::optional<db::Claim> claim_preferring_ready_beds() {
    const auto building = [&](const std::string& key) {  // read afresh: another slot may have just reserved it
      std::lock_guard lock(sh_.m);
      const auto it = sh_.beds.find(key);
      return sh_.reserved.count(key) > 0 || (it != sh_.beds.end() && it->second.wait_for(std::chrono::seconds(0)) != std::future_status::ready);
    };
    std::vector<std::int64_t> skip;
    std::optional<db::Claim> c;
    std::string key;
    for (int tries = 0; tries < 64; ++tries) {
      c = store_.claim(sh_.worker, sh_.opt->study, sh_.opt->stale_s, sh_.opt->max_attempts, skip);
      if (!c || c->has_checkpoint) break;
      key = job_bed_key(*c);
      if (key.empty() || !building(key)) break;
      store_.release(c->id, c->token);
      skip.push_back(c->id);
      c.reset();
    }
    if (!c) {
      c = store_.claim(sh_.worker, sh_.opt->study, sh_.opt->stale_s, sh_.opt->max_attempts);
      key = c && !c->has_checkpoint ? job_bed_key(*c) : "";
    }
    // A bed not built yet in this process is reserved at once, so that the other slots take
    // jobs of other beds (and build those at the same time) instead of waiting for this one.
    if (c && !c->has_checkpoint && !key.empty()) {
      std::lock_guard lock(sh_.m);
      if (!sh_.beds.count(key) && !sh_.reserved.count(key)) {
        sh_.reserved.emplace(key, index_);
        reserved_ = key;
      }
    }
    return c;
  }

  // The key of the bed a claimed job needs; empty when its parameters do not resolve
  // (run_job reports why).
  static std::string job_bed_key(const db::Claim& c) {
    try {
      if (is_biaxial_params(c.params)) return dem::scenes::bed_key(resolve(biaxial_job_from_params(c.params)).sample);
      return dem::scenes::bed_key(resolve(inputs_from_params(c.params)).bed);
    } catch (const std::exception&) {
      return "";
    }
  }

  void drop_reservation() {  // only this slot's own: the key may have been reserved again by another since
    if (reserved_.empty()) return;
    std::lock_guard lock(sh_.m);
    const auto it = sh_.reserved.find(reserved_);
    if (it != sh_.reserved.end() && it->second == index_) sh_.reserved.erase(it);
    reserved_.clear();
  }

  void show(const std::string& phase, double progress, double rate) {
    std::lock_guard lock(sh_.m);
    SlotView& v = sh_.slots[static_cast<std::size_t>(index_)];
    v.phase = phase, v.progress = progress, v.rate = rate;
  }

  std::shared_ptr<const dem::scenes::Bed> bed_for(const dem::scenes::BedSpec& spec, TbbExecutor& ex, double& seconds) {
    const std::string key = dem::scenes::bed_key(spec);
    std::promise<std::shared_ptr<const dem::scenes::Bed>> mine;
    std::shared_future<std::shared_ptr<const dem::scenes::Bed>> wait;
    bool build = false;
    {
      std::lock_guard lock(sh_.m);
      auto it = sh_.beds.find(key);
      if (it == sh_.beds.end()) {
        wait = mine.get_future().share();
        sh_.beds.emplace(key, wait);
        build = true;
        sh_.reserved.erase(key);  // the future stands for it now
        if (reserved_ == key) reserved_.clear();
      } else {
        wait = it->second;
      }
    }
    if (!build) {
      show("bed wait", 0, 0);
      return wait.get();
    }
    try {
      std::optional<std::vector<std::uint8_t>> stored;
      {
        Timer t(store_seconds_);
        stored = store_.bed(key);
      }
      std::shared_ptr<const dem::scenes::Bed> bed;
      if (stored) {
        try {
          auto b = std::make_shared<dem::scenes::Bed>(dem::scenes::Bed::load(*stored));
          if (b->key == key) bed = b;
        } catch (const std::exception& e) {
          note("the stored bed " + key + " is unreadable (" + e.what() + "); building it again");
        }
      }
      if (!bed) {
        const auto t0 = clock_type::now();
        auto b = std::make_shared<dem::scenes::Bed>(dem::scenes::generate_bed(spec, &ex, [&](const char* phase, double x) {
          if (stopping()) throw Stopped{};
          show(std::string("bed ") + phase, x, 0);
        }));
        if (!b->stats.settled)
          throw std::runtime_error(dem::scenes::not_settled_message(b->stats, spec));
        seconds = std::chrono::duration<double>(clock_type::now() - t0).count();
        Timer t(store_seconds_);
        store_.put_bed(key, dem::scenes::bed_canonical(spec), b->save(), b->stats.elements, seconds);
        bed = b;
      }
      mine.set_value(bed);
      return bed;
    } catch (...) {
      // Jobs waiting for this bed see the same failure; the next claim builds it afresh.
      mine.set_exception(std::current_exception());
      std::lock_guard lock(sh_.m);
      sh_.beds.erase(key);
      throw;
    }
  }

  // A wheel test: its bed (built once per process), the test, checkpoints at intervals,
  // and everything it measured in one transaction.
  void run_wheel(const db::Claim& c, int threads) {
    const auto t0 = clock_type::now();
    const WheelInputs in = inputs_from_params(c.params);
    const WheelSetup setup = resolve(in);
    // A given bed is read from its file at each run: it must still hold the disks queued.
    if (!in.bed.bed_csv.empty() && job_identity(c.params + "\n" + dem::scenes::bed_canonical(setup.bed)) != c.identity)
      throw std::runtime_error("bed_csv " + in.bed.bed_csv +
                               " does not hold the bed this job was queued with (the file changed since study add, or the "
                               "engine's physics version did): put the file back, or add the study again");
    TbbExecutor ex(threads);
    std::unique_ptr<dem::scenes::WheelTest> test;
    double bed_seconds = 0;
    std::string bed_key = dem::scenes::bed_key(setup.bed);
    double before = 0;  // wall time of earlier attempts, up to the checkpoint this one resumes from
    if (c.has_checkpoint) {
      std::optional<db::Store::Checkpoint> cp;
      {
        Timer t(store_seconds_);
        cp = store_.checkpoint(c.id);
      }
      if (cp) {
        try {
          test = std::make_unique<dem::scenes::WheelTest>(setup.test, setup.bed, cp->state, &ex);
          before = cp->seconds;
        } catch (const std::runtime_error& e) {
          note("job " + std::to_string(c.id) + ": its checkpoint is unreadable (" + e.what() + "); starting afresh");
        }
        if (test) store_.note_resume(c.id);
      }
    }
    // Every slip of a setting lowers and sinks the same wheel into the same bed: the first
    // job to find it at rest keeps that state with the beds, and the others drive from there.
    const std::string rest_params = at_rest_params(in);
    const std::string rest_key = job_identity(rest_params + "\n" + dem::scenes::bed_canonical(setup.bed) + "\nwheel at rest");
    if (!test) {
      std::optional<std::vector<std::uint8_t>> rest;
      {
        Timer t(store_seconds_);
        rest = store_.bed(rest_key);
      }
      if (rest) {
        try {
          test = std::make_unique<dem::scenes::WheelTest>(setup.test, setup.bed, *rest, &ex);
          test->drive_from_rest();
          std::lock_guard lock(sh_.m);
          ++sh_.from_rest;
        } catch (const std::exception& e) {
          note("job " + std::to_string(c.id) + ": the stored wheel at rest " + rest_key + " is unusable (" + e.what() +
               "); sinking the wheel again");
          test.reset();
        }
      }
    }
    if (!test) {
      const auto bed = bed_for(setup.bed, ex, bed_seconds);
      show("place", 0, 0);
      test = std::make_unique<dem::scenes::WheelTest>(setup.test, *bed, setup.bed, &ex);
      test->hold_at_rest();
    }
    auto last_checkpoint = clock_type::now(), last_progress = clock_type::now();
    const double elements = static_cast<double>(test->world().element_count());
    std::int64_t steps = 0;
    const auto run_start = clock_type::now();
    while (!test->advance(200)) {
      if (test->at_rest()) {
        Timer t(store_seconds_);
        store_.put_bed(rest_key, "wheel at rest on bed " + bed_key + ": " + rest_params, test->save(), test->world().element_count(),
                       std::chrono::duration<double>(clock_type::now() - t0).count());
        test->drive_from_rest();
      }
      steps += 200;
      const auto now = clock_type::now();
      const double rate = elements * static_cast<double>(steps) / std::chrono::duration<double>(now - run_start).count();
      show(dem::scenes::to_string(test->phase()), test->progress(), rate);
      if (stopping()) {
        Timer t(store_seconds_);
        store_.save_checkpoint(c.id, c.token, test->save(), dem::scenes::to_string(test->phase()), test->progress(),
                               before + std::chrono::duration<double>(clock_type::now() - t0).count());
        store_.release(c.id, c.token);
        std::lock_guard lock(sh_.m);
        ++sh_.stopped;
        return;
      }
      if (std::chrono::duration<double>(now - last_checkpoint).count() >= sh_.opt->checkpoint_s) {
        Timer t(store_seconds_);
        if (!store_.save_checkpoint(c.id, c.token, test->save(), dem::scenes::to_string(test->phase()), test->progress(),
                                    before + std::chrono::duration<double>(clock_type::now() - t0).count())) {
          note("job " + std::to_string(c.id) + " was taken from this runner (cancelled, or requeued after a missed heartbeat)");
          return;
        }
        last_checkpoint = clock_type::now();
      } else if (std::chrono::duration<double>(now - last_progress).count() >= 5) {
        Timer t(store_seconds_);
        store_.set_progress(c.id, c.token, dem::scenes::to_string(test->phase()), test->progress());
        last_progress = now;
      }
    }
    const dem::scenes::WheelResult& r = test->result();
    const double wall = before + std::chrono::duration<double>(clock_type::now() - t0).count();
    const double run_s = std::chrono::duration<double>(clock_type::now() - run_start).count();
    const double rate = run_s > 0 ? elements * static_cast<double>(steps) / run_s : 0;
    std::vector<db::SeriesRow> series;
    for (const auto& s : r.series)
      series.push_back({s.t, s.x, s.drawbar_pull, s.vertical, s.torque, s.torque_paper, s.sinkage, s.lug_sinkage, s.slip});
    std::vector<db::SnapshotRow> snaps;
    for (const auto& s : r.snapshots) {
      db::SnapshotRow row{s.t, s.wheel_x, s.wheel_y, s.wheel_angle, static_cast<std::int64_t>(s.x.size()),
                          static_cast<std::int64_t>(s.cx.size()), {}, {}, {}, {}};
      row.element_data = interleave<float>({&s.x, &s.y, &s.r, &s.vx, &s.vy});
      row.element_body = interleave<std::int32_t>({&s.body});
      if (!s.cx.empty()) row.contact_data = interleave<float>({&s.cx, &s.cy, &s.cfx, &s.cfy}), row.contact_pairs = interleave<std::int32_t>({&s.ca, &s.cb});
      snaps.push_back(std::move(row));
    }
    bool stored = false;
    {
      Timer t(store_seconds_);
      stored = finish_with_retries(c, result_row(r, setup, bed_key, bed_seconds, wall, rate), series, snaps);
    }
    std::lock_guard lock(sh_.m);
    if (stored) ++sh_.done;
    sh_.job_seconds += wall - before;  // this process's share
  }

  // A biaxial test (a calibration's): its sample from the beds (built once per process, as a
  // wheel job's bed), the test, and its biaxial_tests row with the job's results in one
  // transaction. A test is short and is not checkpointed: a stopped one starts again. A test
  // that the store holds already (a calibration run before calibrations queued their tests)
  // is taken as it is.
  void run_biaxial(const db::Claim& c, int threads) {
    const auto t0 = clock_type::now();
    const BiaxialSetup setup = resolve(biaxial_job_from_params(c.params));
    TbbExecutor ex(threads);
    std::optional<db::BiaxialRow> row;
    {
      Timer t(store_seconds_);
      row = store_.biaxial_test(setup.key);
    }
    double bed_seconds = 0;
    if (!row || row->spec != setup.spec) {
      const auto bed = bed_for(setup.sample, ex, bed_seconds);
      const auto t1 = clock_type::now();
      auto last_progress = t1;
      const dem::scenes::BiaxialResult r =
          dem::scenes::run_biaxial_test(setup.test, *bed, setup.sample, &ex, [&](const char* phase, double x) {
            if (stopping()) throw Stopped{};
            show(phase, x, 0);
            const auto now = clock_type::now();
            if (std::chrono::duration<double>(now - last_progress).count() >= 5) {
              Timer t(store_seconds_);
              store_.set_progress(c.id, c.token, phase, x);
              last_progress = now;
            }
          });
      row = biaxial_row(r, setup, std::chrono::duration<double>(clock_type::now() - t1).count());
    }
    const double wall = std::chrono::duration<double>(clock_type::now() - t0).count();
    db::ResultRow result;
    double elements = 0;
    for (const auto& [name, v] : row->numbers)
      if (name == "elements") elements = v;
    result.numbers = {{"elements", elements}, {"bed_seconds", bed_seconds}, {"wall_seconds", wall}};
    result.texts = {{"bed_key", dem::scenes::bed_key(setup.sample)}, {"engine_version", engine_version()}};
    bool stored = false;
    {
      Timer t(store_seconds_);
      stored = finish_with_retries(c, result, {}, {}, &*row);
    }
    std::lock_guard lock(sh_.m);
    if (stored) ++sh_.done;
    sh_.job_seconds += wall;
  }

  void run_job(const db::Claim& c, int threads) {
    try {
      if (is_biaxial_params(c.params)) run_biaxial(c, threads);
      else run_wheel(c, threads);
    } catch (const Stopped&) {
      give_back(c);
      std::lock_guard lock(sh_.m);
      ++sh_.stopped;
    } catch (const db::Error& e) {
      if (e.store_unwritable()) {
        // The store, not the job, failed: no attempt is charged and the checkpoint stays.
        note("job " + std::to_string(c.id) + ": the store failed (" + e.what() + "); the job goes back to the queue");
        halt(e);
        give_back(c);
        std::lock_guard lock(sh_.m);
        ++sh_.stopped;
        return;
      }
      // An error that would come back on every try (a constraint, a column the store lacks):
      // charged as an attempt, so that --max-attempts ends it instead of a loop.
      note("job " + std::to_string(c.id) + " (" + c.label + "): the store refused it on attempt " + std::to_string(c.attempts) + ": " +
           e.what());
      try {
        store_.fail(c.id, c.token, e.what(), sh_.opt->max_attempts);
      } catch (const std::exception& e2) {
        note(std::string("could not record the failure: ") + e2.what());
      }
      std::lock_guard lock(sh_.m);
      ++sh_.failed;
    } catch (const std::exception& e) {
      note("job " + std::to_string(c.id) + " (" + c.label + ") failed on attempt " + std::to_string(c.attempts) + ": " + e.what());
      try {
        store_.fail(c.id, c.token, e.what(), sh_.opt->max_attempts);
      } catch (const std::exception& e2) {
        note(std::string("could not record the failure: ") + e2.what());
      }
      std::lock_guard lock(sh_.m);
      ++sh_.failed;
    }
  }

  // A finished job's results are worth a few tries against a busy store; a full or
  // read-only one will not change by waiting.
  bool finish_with_retries(const db::Claim& c, const db::ResultRow& row, const std::vector<db::SeriesRow>& series,
                           const std::vector<db::SnapshotRow>& snaps, const db::BiaxialRow* biaxial = nullptr) {
    for (int attempt = 1;; ++attempt) {
      try {
        return store_.finish(c.id, c.token, row, series, snaps, biaxial);
      } catch (const db::Error& e) {
        if (attempt == 5 || e.code != SQLITE_BUSY) throw;
        note("job " + std::to_string(c.id) + ": storing its results failed (" + e.what() + "); trying again");
        std::this_thread::sleep_for(std::chrono::seconds(attempt));
      }
    }
  }

  void note(const std::string& m) {
    std::lock_guard lock(sh_.m);
    sh_.messages.push_back(m);
  }

  bool stopping() const { return g_stop || sh_.halt; }

  // Back to the queue, its checkpoint kept. If even that fails, the job's heartbeat goes
  // stale (or its process is seen gone) and the next claim requeues it.
  void give_back(const db::Claim& c) {
    try {
      store_.release(c.id, c.token);
    } catch (const db::Error&) {
    }
  }

  void halt(const db::Error& e) {
    std::lock_guard lock(sh_.m);
    if (!sh_.halt) sh_.halt_reason = e.what();
    sh_.halt = true;
  }

  Shared& sh_;
  int index_;
  db::Store store_;
  double store_seconds_ = 0;  // this slot's time in the store, added to the total at the end
  std::string reserved_;      // the bed this slot reserved in Shared::reserved, until it starts it
};

std::string duration(double s) {
  char b[32];
  if (s < 90) std::snprintf(b, sizeof b, "%.0f s", s);
  else if (s < 5400) std::snprintf(b, sizeof b, "%.0f min", s / 60);
  else std::snprintf(b, sizeof b, "%.1f h", s / 3600);
  return b;
}

}  // namespace

bool stop_requested() { return g_stop != 0; }

RunSummary run_jobs(const RunOptions& o) {
  if (o.threads < 0) throw std::invalid_argument("--threads = " + std::to_string(o.threads) + " must be >= 0 (0 = all cores)");
  if (!(o.checkpoint_s > 0)) throw std::invalid_argument("--checkpoint-s must be > 0");
  if (!(o.stale_s >= 3 * kHeartbeatSeconds))
    throw std::invalid_argument("--stale-s = " + std::to_string(o.stale_s) + " must be at least " + std::to_string(3 * kHeartbeatSeconds) +
                                " s: runners heartbeat every " + std::to_string(kHeartbeatSeconds) +
                                " s, and a shorter limit would take live runners' jobs");
  if (o.max_attempts < 1) throw std::invalid_argument("--max-attempts must be >= 1");
  db::Store store = db::Store::open(o.db, false);
  if (!o.study.empty() && !store.study(o.study))
    throw std::invalid_argument("no study named '" + o.study + "' in " + o.db + " (regolith study list shows them)");
  const int n = o.threads > 0 ? o.threads : default_threads();
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(n));

  Shared sh;
  sh.opt = &o;
  sh.worker = db::this_worker();
  sh.slots.resize(static_cast<std::size_t>(n));
  int total = 0, done_before = 0;
  for (const auto& c : store.counts(o.study)) {
    if (c.status != "cancelled" && c.status != "failed") total += c.jobs;
    if (c.status == "done") done_before = c.jobs;
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::atomic<int> active{n};
  std::vector<std::thread> threads;
  for (int s = 0; s < n; ++s)
    threads.emplace_back([&, s] {
      try {
        Slot slot(sh, s);
        slot.loop();
      } catch (const std::exception& e) {
        // A slot that cannot even open the store: the runner stops and says why.
        std::lock_guard lock(sh.m);
        sh.messages.push_back(std::string("job slot stopped: ") + e.what());
        if (!sh.halt) sh.halt_reason = e.what();
        sh.halt = true;
      }
      --active;
    });

  const bool tty = isatty(fileno(stderr)) != 0;
  const auto start = clock_type::now();
  auto last_beat = start, last_log = start;
  int drawn = 0;
  bool told_stop = false, told_halt = false;
  const auto draw = [&](bool final) {
    std::lock_guard lock(sh.m);
    const double elapsed = std::chrono::duration<double>(clock_type::now() - start).count();
    double rate = 0, running_cost = 0;
    int running = 0;
    for (const SlotView& v : sh.slots)
      if (v.busy) rate += v.rate, running_cost += v.progress, ++running;
    // ETA from finished jobs' pace: remaining jobs times the mean time per job so far.
    const int finished = sh.done + sh.failed;
    const int remaining = total - done_before - finished;
    std::string eta = "-";
    if (finished > 0 && remaining > 0) eta = duration(elapsed / (finished + running_cost) * (remaining - running_cost));
    char totals[256];
    // Biaxial tests do not count their steps: a rate is shown only when wheel tests give one.
    char speed[48] = "";
    if (rate > 0) std::snprintf(speed, sizeof speed, ", %.3g element-steps/s", rate);
    std::snprintf(totals, sizeof totals, "jobs %d/%d done, %d failed attempts, %d running, ETA %s%s, %s elapsed",
                  done_before + sh.done, total, sh.failed, running, eta.c_str(), speed, duration(elapsed).c_str());
    if (tty) {
      for (int k = 0; k < drawn; ++k) std::fprintf(stderr, "\033[1A\033[2K");
      drawn = 0;
      for (const std::string& m : sh.messages) std::fprintf(stderr, "%s\n", m.c_str());
      sh.messages.clear();
      if (!final)
        for (std::size_t k = 0; k < sh.slots.size(); ++k) {
          const SlotView& v = sh.slots[k];
          if (!v.busy) continue;
          char slot_speed[48] = "";
          if (v.rate > 0) std::snprintf(slot_speed, sizeof slot_speed, "  %.3g el-steps/s", v.rate);
          std::fprintf(stderr, "  [%zu] %-40.40s %-11s %5.1f %%%s  (%d thread%s)\n", k + 1, v.label.c_str(), v.phase.c_str(),
                       100 * v.progress, slot_speed, v.threads, v.threads == 1 ? "" : "s");
          ++drawn;
        }
      std::fprintf(stderr, "%s\n", totals);
      ++drawn;
      if (final) drawn = 0;
    } else {
      for (const std::string& m : sh.messages) std::fprintf(stderr, "regolith run: %s\n", m.c_str());
      sh.messages.clear();
      std::fprintf(stderr, "regolith run: %s\n", totals);
    }
    std::fflush(stderr);
  };
  while (active > 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const auto now = clock_type::now();
    if (sh.halt && !told_halt) {
      told_halt = true;
      std::lock_guard lock(sh.m);
      sh.messages.push_back("stopping: the store cannot be written; running jobs go back to the queue with their last checkpoints");
    }
    if (g_stop && !told_stop) {
      told_stop = true;
      std::lock_guard lock(sh.m);
      sh.messages.push_back("stopping: running jobs checkpoint and go back to the queue (a second signal kills at once)");
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
    }
    if (std::chrono::duration<double>(now - last_beat).count() >= kHeartbeatSeconds) {
      try {
        store.heartbeat(sh.worker);
      } catch (const std::exception& e) {
        std::lock_guard lock(sh.m);
        sh.messages.push_back(std::string("heartbeat failed: ") + e.what());
      }
      last_beat = now;
    }
    if (tty ? true : std::chrono::duration<double>(now - last_log).count() >= o.log_s) {
      if (tty) {
        static auto last_draw = now;
        if (std::chrono::duration<double>(now - last_draw).count() < 0.5 && !told_stop) continue;
        last_draw = now;
      }
      draw(false);
      last_log = now;
    }
  }
  for (std::thread& t : threads) t.join();
  draw(true);
  const double overhead = sh.job_seconds > 0 ? 100 * sh.store_seconds / sh.job_seconds : 0;
  std::fprintf(stderr,
               "regolith run: %d done, %d failed attempts, %d stopped and queued again; %d drove from a wheel already at rest; "
               "store time %.2f s of %.1f s job time (%.2f %%)\n",
               sh.done, sh.failed, sh.stopped, sh.from_rest, sh.store_seconds, sh.job_seconds, overhead);
  const RunSummary summary{sh.done, sh.failed, sh.stopped, sh.halt.load(), g_stop != 0};
  if (sh.halt) {
    std::fprintf(stderr,
                 "regolith run: stopped because the store cannot be written: %s\n"
                 "regolith run: what was stored before is intact; run again once it can be written, and the jobs resume from their checkpoints\n",
                 sh.halt_reason.c_str());
    g_exit_code = 1;
  } else if (g_stop) {
    g_exit_code = 130;
  } else if (sh.failed > 0) {
    g_exit_code = 1;
  }
  return summary;
}

void add_run_command(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Work through the pending jobs of the store, longest first, one job per thread; when fewer jobs than\n"
      "threads remain, the spare threads go inside the engine. Several runners may share one store: a job is\n"
      "claimed in one transaction and runs once. Running jobs checkpoint every --checkpoint-s seconds; Ctrl-C\n"
      "(SIGINT) or SIGTERM checkpoints them and puts them back in the queue, and the next run resumes them to\n"
      "the same bits. A job whose runner died (on this host, or no heartbeat for --stale-s) is requeued.");
  cmd->add_option("--db", o->db, "the store, an SQLite file")->capture_default_str();
  cmd->add_option("--study", o->study, "only this study's jobs");
  cmd->add_option("--threads", o->threads, "threads in all (0 = all cores)")->capture_default_str();
  cmd->add_option("--max-jobs", o->max_jobs, "claim at most this many jobs, then stop (0 = no limit)")->capture_default_str();
  cmd->add_option("--checkpoint-s", o->checkpoint_s, "seconds between checkpoints of a running job")->capture_default_str();
  cmd->add_option("--stale-s", o->stale_s, "requeue a running job whose worker has not heartbeated for this long, s")
      ->capture_default_str();
  cmd->add_option("--max-attempts", o->max_attempts, "a job that fails this many times is marked failed")->capture_default_str();
  cmd->add_option("--log-s", o->log_s, "seconds between progress lines when stderr is not a terminal")->capture_default_str();
  cmd->add_option("--max-store-mb", o->max_store_mb,
                  "stop before the store grows past this many MB, as on a full disk (a quota on a shared disk; 0 = no limit)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->callback([o] { run_jobs(*o); });
}

}  // namespace runner
