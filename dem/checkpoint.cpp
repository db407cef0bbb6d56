// Checkpoints: the world's full state as bytes (little-endian host layout, versioned), and
// back. Everything that shapes later steps is saved, including the neighbour list and the
// reference positions of the last rebuild, so a resumed run repeats the same bits.
#include <cstring>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "dem/bytes.hpp"
#include "dem/hash.hpp"
#include "dem/world.hpp"

namespace dem {
namespace {

constexpr char kMagic[8] = {'R', 'G', 'L', 'T', 'H', 'C', 'K', 'P'};
// 2: bonds. 3: no gather lists (bodies add their contacts as they come), and the contacts'
// forces only where they were kept (World::keep_contact_forces). 4: the disk-capsule pairs'
// own skin. Formats 2 and 3 are still read.
constexpr std::uint32_t kFormat = 4;

void put_material(ByteWriter& w, const MaterialDef& m) {
  w.str(m.name);
  for (double v : {m.density, m.kn, m.ks, m.friction, m.damping_ratio, m.damping_ratio_t, m.rolling_friction,
                   m.rolling_stiffness_coeff})
    w.pod(v);
  w.pod<std::uint8_t>(static_cast<std::uint8_t>(m.rolling));
  w.pod<std::uint8_t>(m.boundary);
}

MaterialDef get_material(ByteReader& r) {
  MaterialDef m;
  m.name = r.str();
  for (double* v : {&m.density, &m.kn, &m.ks, &m.friction, &m.damping_ratio, &m.damping_ratio_t, &m.rolling_friction,
                    &m.rolling_stiffness_coeff})
    *v = r.pod<double>();
  const auto rolling = r.pod<std::uint8_t>();
  if (rolling > 2) ByteReader::fail("rolling model " + std::to_string(rolling));
  m.rolling = static_cast<RollingModel>(rolling);
  m.boundary = r.flag();
  return m;
}

// Structs with padding are written field by field, so that no uninitialised byte reaches
// the file (or the state hash).
void put_def(ByteWriter& w, const WorldDef& d) {
  for (double v : {d.xmin, d.ymin, d.xmax, d.ymax, d.gx, d.gy, d.dt_safety, d.dt, d.skin, d.max_overlap_ratio,
                   d.energy_tolerance, d.bond_safety})
    w.pod(v);
  w.pod<std::uint8_t>(d.mass_model == MassModel::disk ? 0 : 1);
  w.pod<std::uint8_t>(d.check_energy);
  w.pod<std::uint8_t>(d.allow_unstable_dt);
}

WorldDef get_def(ByteReader& r) {
  WorldDef d;
  for (double* v : {&d.xmin, &d.ymin, &d.xmax, &d.ymax, &d.gx, &d.gy, &d.dt_safety, &d.dt, &d.skin,
                    &d.max_overlap_ratio, &d.energy_tolerance, &d.bond_safety})
    *v = r.pod<double>();
  const auto model = r.pod<std::uint8_t>();
  if (model > 1) ByteReader::fail("mass model " + std::to_string(model));
  d.mass_model = model == 0 ? MassModel::disk : MassModel::sphere;
  d.check_energy = r.flag();
  d.allow_unstable_dt = r.flag();
  return d;
}

void put_pair(ByteWriter& w, const PairParams& p) {
  for (double v : {p.kn, p.ks, p.friction, p.zeta_n, p.zeta_t, p.rolling_friction, p.rolling_stiffness_coeff}) w.pod(v);
  w.pod<std::uint8_t>(static_cast<std::uint8_t>(p.rolling));
}

PairParams get_pair(ByteReader& r) {
  PairParams p;
  for (double* v : {&p.kn, &p.ks, &p.friction, &p.zeta_n, &p.zeta_t, &p.rolling_friction, &p.rolling_stiffness_coeff})
    *v = r.pod<double>();
  const auto rolling = r.pod<std::uint8_t>();
  if (rolling > 2) ByteReader::fail("rolling model " + std::to_string(rolling));
  p.rolling = static_cast<RollingModel>(rolling);
  return p;
}

// Three fields of an array of records (the disks' centres and radii, the bodies' forces) as
// three arrays, and back.
template <class Record>
void put_fields(ByteWriter& w, const std::vector<Record>& in, std::initializer_list<double Record::*> fields) {
  std::vector<double> v(in.size());
  for (double Record::*f : fields) {
    for (std::size_t k = 0; k < v.size(); ++k) v[k] = in[k].*f;
    w.vec(v);
  }
}

template <class Record>
void get_fields(ByteReader& r, std::vector<Record>& out, double Record::*a, double Record::*b, double Record::*c) {
  std::vector<double> va, vb, vc;
  r.vec(va), r.vec(vb), r.vec(vc);
  if (vb.size() != va.size() || vc.size() != va.size()) ByteReader::fail("inconsistent array sizes or indices");
  out.resize(va.size());
  for (std::size_t k = 0; k < va.size(); ++k) out[k].*a = va[k], out[k].*b = vb[k], out[k].*c = vc[k];
}

}  // namespace

// One list of every state member, used by both directions so they cannot drift apart.
// The disks' centres and radii go between the two parts, as three arrays.
// The bodies' contact forces go between the first two parts, as three arrays.
#define REGOLITH_WORLD_STATE_BODIES(X) X(bx_) X(by_) X(ba_) X(bvx_) X(bvy_) X(bw_)
#define REGOLITH_WORLD_STATE_BODIES_2(X) \
  X(bm_) X(bi_) X(binv_m_) X(binv_i_) X(bex_) X(bey_) X(bfix_) X(belem_) X(bcap_)
#define REGOLITH_WORLD_STATE(X)                                                                             \
  X(ex_lx_) X(ex_ly_) X(ex_xref_) X(ex_yref_) X(ex_body_) X(ex_mat_) X(cp_lax_) X(cp_lay_) X(cp_lbx_)         \
  X(cp_lby_) X(cp_ax_) X(cp_ay_) X(cp_bx_) X(cp_by_) X(cp_refx_) X(cp_refy_) X(cp_r_) X(cp_body_) X(cp_mat_)   \
  X(ct_a_) X(ct_b_) X(ct_pair_) X(ct_sqrt_meff_) X(ct_spring_) X(ct_roll_)
#define REGOLITH_WORLD_STATE_BONDS(X)                                                                       \
  X(bond_a_) X(bond_b_) X(bond_k_) X(bond_zeta_) X(bond_c_) X(bond_rest_) X(bond_fx_) X(bond_fy_) X(excl_a_) X(excl_b_)

std::vector<std::uint8_t> World::save() const {
  ByteWriter w;
  w.out.insert(w.out.end(), kMagic, kMagic + 8);
  w.pod(kFormat);
  w.pod(kPhysicsVersion);
  put_def(w, def_);
  w.pod<std::uint64_t>(materials_.materials().size());
  for (const MaterialDef& m : materials_.materials()) put_material(w, m);
  w.pod<std::uint64_t>(materials_.overrides().size());
  for (const auto& [ab, p] : materials_.overrides()) {
    w.pod(ab.first);
    w.pod(ab.second);
    put_pair(w, p);
  }
#define X(m) w.vec(m);
  REGOLITH_WORLD_STATE_BODIES(X)
  put_fields(w, bforce_, {&ForceRecord::fx, &ForceRecord::fy, &ForceRecord::tq});
  REGOLITH_WORLD_STATE_BODIES_2(X)
  put_fields(w, disk_, {&DiskRecord::x, &DiskRecord::y, &DiskRecord::r});
  REGOLITH_WORLD_STATE(X)
  static const std::vector<ContactOut> kNone;
  w.vec(contact_forces_kept_ ? ct_out_ : kNone);
  REGOLITH_WORLD_STATE_BONDS(X)
#undef X
  w.pod<std::uint64_t>(servos_.size());
  for (const auto& [b, d] : servos_) {
    w.pod<std::uint32_t>(b);
    w.pod<std::int32_t>(d.axis);
    for (double v : {d.target, d.gain, d.max_speed}) w.pod(v);
  }
  w.pod<std::uint64_t>(n_dd_);
  for (bool b : {prepared_, balance_started_, forces_valid_, need_rebuild_, rolling_on_, contact_forces_kept_})
    w.pod<std::uint8_t>(b);
  for (double v : {dt_, dt_crit_, skin_, skin_cap_, growth_, time_, energy_offset_, energy_floor_, energy_min_, bond_elastic_})
    w.pod(v);
  w.pod<std::int32_t>(substeps_);
  w.pod(energy_);
  w.pod(counters_);
  w.pod<std::uint8_t>(static_cast<std::uint8_t>(status_.reason));
  w.str(status_.message);
  return std::move(w.out);
}

World World::load(std::span<const std::uint8_t> bytes) {
  ByteReader r(bytes);
  r.need(8);
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) ByteReader::fail("not a regolith world checkpoint (bad magic)");
  r.at = 8;
  // Not damage, an older (or newer) writer: said as such.
  const auto format = r.pod<std::uint32_t>();
  if (format < 2 || format > kFormat)
    throw std::runtime_error("checkpoint of format " + std::to_string(format) + ", this build reads formats 2 to " +
                             std::to_string(kFormat));
  if (const auto v = r.pod<int>(); v != kPhysicsVersion)
    throw std::runtime_error("checkpoint written by physics version " + std::to_string(v) + ", this engine is " +
                             std::to_string(kPhysicsVersion));
  World w;
  w.def_ = get_def(r);
  const auto nm = r.pod<std::uint64_t>();
  if (nm > 65535) ByteReader::fail("material count " + std::to_string(nm));
  for (std::uint64_t k = 0; k < nm; ++k) w.materials_.add(get_material(r));
  const auto no = r.pod<std::uint64_t>();
  if (no > nm * nm) ByteReader::fail("pair override count " + std::to_string(no));
  for (std::uint64_t k = 0; k < no; ++k) {
    const int a = r.pod<int>(), b = r.pod<int>();
    w.materials_.set_pair(a, b, get_pair(r));
  }
#define X(m) r.vec(w.m);
  REGOLITH_WORLD_STATE_BODIES(X)
  get_fields(r, w.bforce_, &ForceRecord::fx, &ForceRecord::fy, &ForceRecord::tq);
  REGOLITH_WORLD_STATE_BODIES_2(X)
  get_fields(r, w.disk_, &DiskRecord::x, &DiskRecord::y, &DiskRecord::r);
  REGOLITH_WORLD_STATE(X)
  r.vec(w.ct_out_);
  if (format == 2) {  // the bodies' gather lists: derived now
    std::vector<std::uint32_t> begin, refs;
    r.vec(begin), r.vec(refs);
  }
  REGOLITH_WORLD_STATE_BONDS(X)
#undef X
  const auto ns = r.pod<std::uint64_t>();
  if (ns > w.bx_.size()) ByteReader::fail("servo count " + std::to_string(ns));
  for (std::uint64_t k = 0; k < ns; ++k) {
    const auto b = r.pod<std::uint32_t>();
    ServoDef d;
    d.axis = r.pod<std::int32_t>();
    for (double* v : {&d.target, &d.gain, &d.max_speed}) *v = r.pod<double>();
    if (b >= w.bx_.size() || (d.axis != 0 && d.axis != 1)) ByteReader::fail("servo on body " + std::to_string(b));
    w.servos_.push_back({b, d});
  }
  w.n_dd_ = r.pod<std::uint64_t>();
  for (bool* b : {&w.prepared_, &w.balance_started_, &w.forces_valid_, &w.need_rebuild_, &w.rolling_on_}) *b = r.flag();
  w.contact_forces_kept_ = format == 2 ? w.forces_valid_ : r.flag();
  if (format == 2 && !w.contact_forces_kept_) w.ct_out_.clear();
  for (double* v : {&w.dt_, &w.dt_crit_, &w.skin_}) *v = r.pod<double>();
  // Before format 4 every pair had the one skin.
  w.skin_cap_ = format >= 4 ? r.pod<double>() : w.skin_;
  for (double* v : {&w.growth_, &w.time_, &w.energy_offset_, &w.energy_floor_, &w.energy_min_, &w.bond_elastic_})
    *v = r.pod<double>();
  w.substeps_ = r.pod<std::int32_t>();
  w.energy_ = r.pod<Energy>();
  w.counters_ = r.pod<StepCounters>();
  const auto reason = r.pod<std::uint8_t>();
  if (reason > static_cast<std::uint8_t>(StopReason::energy_growth)) ByteReader::fail("stop reason " + std::to_string(reason));
  w.status_.reason = static_cast<StopReason>(reason);
  w.status_.message = r.str();
  // Cross-checks that keep a damaged file from indexing out of bounds.
  const std::size_t nb = w.bx_.size(), ne = w.disk_.size(), nc = w.ct_a_.size();
  bool ok = w.belem_.size() == nb + 1 && w.bcap_.size() == nb + 1 && w.belem_.back() == ne &&
            w.bcap_.back() == w.cp_r_.size() && w.n_dd_ <= nc && w.ct_b_.size() == nc && w.ct_spring_.size() == nc &&
            w.ex_body_.size() == ne && w.ct_out_.size() == (w.contact_forces_kept_ ? nc : 0);
  for (std::size_t c = 0; ok && c < nc; ++c)
    ok = w.ct_a_[c] < ne && (c < w.n_dd_ ? w.ct_b_[c] < ne : w.ct_b_[c] < w.cp_r_.size());
  for (std::uint32_t b : w.ex_body_) ok = ok && b < nb;
  for (std::uint32_t b : w.cp_body_) ok = ok && b < nb;
  const std::size_t ncap = w.cp_r_.size();
  for (const auto* v : {&w.by_, &w.ba_, &w.bvx_, &w.bvy_, &w.bw_, &w.bm_, &w.bi_, &w.binv_m_,
                        &w.binv_i_})
    ok = ok && v->size() == nb;
  ok = ok && w.bforce_.size() == nb && w.bfix_.size() == nb && (w.bex_.empty() || (w.bex_.size() == nb && w.bey_.size() == nb));
  for (const auto* v : {&w.ex_lx_, &w.ex_ly_, &w.ex_xref_, &w.ex_yref_}) ok = ok && v->size() == ne;
  ok = ok && w.ex_mat_.size() == ne && w.ex_body_.size() == ne;
  for (const auto* v : {&w.cp_lax_, &w.cp_lay_, &w.cp_lbx_, &w.cp_lby_, &w.cp_ax_, &w.cp_ay_, &w.cp_bx_, &w.cp_by_})
    ok = ok && v->size() == ncap;
  ok = ok && w.cp_refx_.size() == 2 * ncap && w.cp_refy_.size() == 2 * ncap && w.cp_body_.size() == ncap &&
       w.cp_mat_.size() == ncap;
  ok = ok && w.ct_pair_.size() == nc && w.ct_sqrt_meff_.size() == nc && (w.ct_roll_.empty() || w.ct_roll_.size() == nc);
  ok = ok && (!w.rolling_on_ || w.ct_roll_.size() == nc);
  for (std::uint16_t p : w.ct_pair_) ok = ok && p < w.materials_.pairs().size();
  for (std::uint16_t m : w.ex_mat_) ok = ok && m < nm;
  for (std::uint16_t m : w.cp_mat_) ok = ok && m < nm;
  for (std::size_t b = 0; ok && b < nb; ++b) ok = w.belem_[b] <= w.belem_[b + 1] && w.bcap_[b] <= w.bcap_[b + 1];
  ok = ok && static_cast<std::uint8_t>(w.status_.reason) <= static_cast<std::uint8_t>(StopReason::energy_growth);
  ok = ok && static_cast<int>(w.def_.mass_model) <= 1;
  const std::size_t nbond = w.bond_a_.size();
  for (const auto* v : {&w.bond_k_, &w.bond_zeta_, &w.bond_c_, &w.bond_rest_}) ok = ok && v->size() == nbond;
  ok = ok && w.bond_b_.size() == nbond && w.substeps_ >= 1 && w.substeps_ <= 100000000;
  ok = ok && w.def_.bond_safety > 0 && w.def_.bond_safety < 1;
  ok = ok && (nbond == 0 ? w.bond_fx_.empty() && w.bond_fy_.empty() : w.bond_fx_.size() == nb && w.bond_fy_.size() == nb);
  for (std::size_t k = 0; ok && k < nbond; ++k) ok = w.bond_a_[k] < nb && w.bond_b_[k] < nb;
  ok = ok && w.excl_a_.size() == w.excl_b_.size();
  for (std::size_t k = 0; ok && k < w.excl_a_.size(); ++k) ok = w.excl_a_[k] < nb && w.excl_b_[k] < nb;
  if (!ok) ByteReader::fail("inconsistent array sizes or indices");
  w.index_bonds();
  w.index_centred_chunks();
  w.index_scatter();
  w.skip_frozen_runs(w.skip_frozen_runs_);  // a loaded world may be prepared: it skips from its first step
  w.write_body_fields();
  if (r.at != bytes.size()) ByteReader::fail(std::to_string(bytes.size() - r.at) + " trailing bytes");
  return w;
}

std::uint64_t World::state_hash() const { return fnv1a64(save()); }

}  // namespace dem
