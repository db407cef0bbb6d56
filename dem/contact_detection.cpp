// Neighbour search: a uniform cell grid with a Verlet skin for disks, cell sweeps for
// capsules, and the merge that carries tangential history across rebuilds.
#include <algorithm>
#include <cmath>
#include <limits>

#include "dem/geometry.hpp"
#include "dem/world.hpp"

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#include <immintrin.h>
#endif

namespace dem {
namespace {

// Squared distance from p to the segment ab.
inline double segment_dist2(double px, double py, double ax, double ay, double bx, double by) {
  const Point q = closest_on_segment(px, py, ax, ay, bx, by);
  return (q.x - px) * (q.x - px) + (q.y - py) * (q.y - py);
}

// Resizes a contact array, reserving an eighth more when it must grow: the list breathes
// by a few percent between rebuilds, and doubling (resize's own policy) would waste memory.
template <class T>
void fit(std::vector<T>& v, std::size_t n, T value) {
  if (n > v.capacity()) {
    std::vector<T> next;
    next.reserve(n + n / 8);
    next.swap(v);  // v now has the new capacity; the old contents are dropped
  }
  v.assign(n, value);
}

template <class T>
void fit_keep(std::vector<T>& v, std::size_t n) {
  if (n > v.capacity()) v.reserve(n + n / 8);
  v.resize(n);
}

// The candidates of one run of cells for element i (centre xi, yi; radius plus skin ri; body
// bi): each k in [k0, k1) whose element j = items[k] is after i, of another body and within
// reach is written to out, in run order. Returns how many. `out` has room for k1 - k0 + 8.
struct CellRun {
  const std::uint32_t* __restrict items;
  const double* __restrict x;
  const double* __restrict y;
  const double* __restrict r;
  const std::uint32_t* __restrict body;
};
inline std::size_t run_candidates(const CellRun& g, std::uint32_t k0, std::uint32_t k1, std::uint32_t i, double xi,
                                  double yi, double ri, std::uint32_t bi, std::uint32_t* __restrict out) {
  std::size_t m = 0;
  for (std::uint32_t k = k0; k < k1; ++k) {
    const std::uint32_t j = g.items[k];
    const double dx = g.x[k] - xi, dy = g.y[k] - yi, reach = ri + g.r[k];
    out[m] = j;
    m += (j > i) & (g.body[k] != bi) & (dx * dx + dy * dy < reach * reach);
  }
  return m;
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define REGOLITH_SCAN_CLONES 1
// Eight at a time, the kept ones packed to the front of a register and stored whole (a
// compressing store straight to memory is slow on some CPUs). The same test on the same
// numbers, so the same candidates.
[[gnu::target("arch=x86-64-v4")]] std::size_t run_candidates_v4(const CellRun& g, std::uint32_t k0, std::uint32_t k1,
                                                                std::uint32_t i, double xi, double yi, double ri,
                                                                std::uint32_t bi, std::uint32_t* __restrict out) {
  std::size_t m = 0;
  const __m512d vx = _mm512_set1_pd(xi), vy = _mm512_set1_pd(yi), vr = _mm512_set1_pd(ri);
  const __m256i vi = _mm256_set1_epi32(static_cast<int>(i)), vb = _mm256_set1_epi32(static_cast<int>(bi));
  for (std::uint32_t k = k0; k < k1; k += 8) {
    const __mmask8 in = static_cast<__mmask8>((1u << std::min<std::uint32_t>(8, k1 - k)) - 1);
    const __m256i j = _mm256_maskz_loadu_epi32(in, g.items + k);
    const __m512d dx = _mm512_sub_pd(_mm512_maskz_loadu_pd(in, g.x + k), vx);
    const __m512d dy = _mm512_sub_pd(_mm512_maskz_loadu_pd(in, g.y + k), vy);
    const __m512d reach = _mm512_add_pd(vr, _mm512_maskz_loadu_pd(in, g.r + k));
    // Unsigned j > i; the bodies differ; the centres are within reach.
    __mmask8 keep = _mm256_mask_cmpgt_epu32_mask(in, j, vi);
    keep = _mm256_mask_cmpneq_epu32_mask(keep, _mm256_maskz_loadu_epi32(in, g.body + k), vb);
    keep = _mm512_mask_cmp_pd_mask(keep, _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                                   _mm512_mul_pd(reach, reach), _CMP_LT_OQ);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + m), _mm256_maskz_compress_epi32(keep, j));
    m += static_cast<std::size_t>(__builtin_popcount(keep));
  }
  return m;
}
#endif

}  // namespace

void World::grid_dims(double h) {
  const double w = def_.xmax - def_.xmin, hgt = def_.ymax - def_.ymin;
  // Keep the grid no larger than a few cells per element.
  const double max_cells = 2.0 * static_cast<double>(disk_.size()) + 1024.0;
  while ((w / h + 1) * (hgt / h + 1) > max_cells) h *= 1.5;
  cell_h_ = h;
  nx_ = std::max(1, static_cast<int>(std::ceil(w / h)));
  ny_ = std::max(1, static_cast<int>(std::ceil(hgt / h)));
}

World::Skins World::automatic_skin() const {
  double rmin = std::numeric_limits<double>::infinity();
  for (const DiskRecord& d : disk_) rmin = std::min(rmin, d.r);
  if (!std::isfinite(rmin)) return {1e-3, 1e-3};
  // The fastest point of any element, and of any capsule end: |v| + |w| x its distance from
  // its body's centre.
  double vdisk = 0, vcap = 0;
  for (std::size_t b = 0; b < bx_.size(); ++b) {
    const double v = std::hypot(bvx_[b], bvy_[b]), w = std::fabs(bw_[b]);
    if (belem_[b + 1] > belem_[b]) {
      double lever = 0;
      for (std::uint32_t e = belem_[b]; e < belem_[b + 1]; ++e) lever = std::max(lever, std::hypot(ex_lx_[e], ex_ly_[e]));
      vdisk = std::max(vdisk, v + w * lever);
    }
    if (bcap_[b + 1] > bcap_[b]) {
      double lever = 0;
      for (std::uint32_t c = bcap_[b]; c < bcap_[b + 1]; ++c)
        lever = std::max({lever, std::hypot(cp_lax_[c], cp_lay_[c]), std::hypot(cp_lbx_[c], cp_lby_[c])});
      vcap = std::max(vcap, v + w * lever);
    }
  }
  const auto clamped = [&](double skin) {  // NaN speeds: the narrow end
    return skin >= kSkinMin * rmin ? std::min(skin, kSkinMax * rmin) : kSkinMin * rmin;
  };
  return {clamped(2.0 * vdisk * dt_ * kSkinSteps), clamped((vdisk + vcap) * dt_ * kSkinSteps)};
}

void World::rebuild() {
  const std::size_t ne = disk_.size();
  const DiskRecord* disk = disk_.data();
  double rmax = 0;
  for (const DiskRecord& d : disk_) rmax = std::max(rmax, d.r);
  if (def_.skin == 0) {
    const Skins s = automatic_skin();
    skin_ = s.disks, skin_cap_ = s.capsules;
  }
  grid_dims(std::max(2.0 * rmax + skin_, 1e-12));
  const auto cell_of = [&](double x, double y) {
    // Clamped as doubles: a far-away (or non-finite) coordinate must not overflow the cast.
    const double fx = std::clamp((x - def_.xmin) / cell_h_, 0.0, static_cast<double>(nx_ - 1));
    const double fy = std::clamp((y - def_.ymin) / cell_h_, 0.0, static_cast<double>(ny_ - 1));
    const int cx = std::isfinite(fx) ? static_cast<int>(fx) : 0, cy = std::isfinite(fy) ? static_cast<int>(fy) : 0;
    return static_cast<std::uint32_t>(cy * nx_ + cx);
  };

  // Counting sort of the elements into cells; within a cell, elements keep index order.
  const std::size_t ncell = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
  std::vector<std::uint32_t> cell(ne);  // each element's
  for (std::size_t e = 0; e < ne; ++e) cell[e] = cell_of(disk[e].x, disk[e].y);
  cell_start_.assign(ncell + 1, 0);
  for (std::size_t e = 0; e < ne; ++e) ++cell_start_[cell[e] + 1];
  for (std::size_t c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(ne);
  {
    std::vector<std::uint32_t>& fill = count_;
    fill.assign(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t e = 0; e < ne; ++e) cell_items_[fill[cell[e]]++] = static_cast<std::uint32_t>(e);
  }
  // The elements' centres, radii and bodies in cell order: the scan streams through them.
  std::vector<double> gx(ne), gy(ne), gr(ne);
  std::vector<std::uint32_t> gb(ne);
  for (std::size_t k = 0; k < ne; ++k) {
    const std::uint32_t e = cell_items_[k];
    gx[k] = disk[e].x, gy[k] = disk[e].y, gr[k] = disk[e].r, gb[k] = ex_body_[e];
  }
  const bool any_frozen = any_body_frozen();
  const bool any_bonds = !partner_begin_.empty();
  // With bodies frozen, each cell's count of elements that are not: a frozen element with none
  // in its 3 x 3 cells would find only frozen partners, none of which is kept, and is not
  // scanned at all (unless skip_frozen_runs is off, for the test that compares).
  std::vector<std::uint32_t> cell_free;
  const bool skip_still = any_frozen && skip_frozen_runs_;
  if (skip_still) {
    cell_free.assign(ncell, 0);
    for (std::size_t e = 0; e < ne; ++e) cell_free[cell[e]] += (bfix_[ex_body_[e]] & kFrozen) == 0;
  }

  // Keep the old list for the history merge.
  std::swap(old_a_, ct_a_);
  std::swap(old_b_, ct_b_);
  std::swap(old_spring_, ct_spring_);
  std::swap(old_roll_, ct_roll_);
  const std::size_t old_dd = n_dd_;

  // Disk-disk candidates: j > i in the 3x3 block of cells, other body, gap below the skin.
  // The three cells of a row are consecutive in cell order, so each row is one run of the
  // arrays above, tested without branches (run_candidates: the test's outcome is as good as
  // random, and a branch on it was mispredicted about half the time), eight at a time under
  // AVX-512. Two frozen bodies make no contact, nor do two bonded
  // ones: those are rare, and taken out afterwards.
  const CellRun run{cell_items_.data(), gx.data(), gy.data(), gr.data(), gb.data()};
  const std::uint32_t* __restrict start = cell_start_.data();
  const std::uint32_t* __restrict ebody = ex_body_.data();
#ifdef REGOLITH_SCAN_CLONES
  const bool v4 = kernel_isa() == KernelIsa::avx512;
#endif
  const auto scan = [&](std::size_t i, std::vector<std::uint32_t>& f) {
    const int cx = static_cast<int>(cell[i] % static_cast<std::uint32_t>(nx_));
    const int cy = static_cast<int>(cell[i] / static_cast<std::uint32_t>(nx_));
    const double xi = disk[i].x, yi = disk[i].y, ri = disk[i].r + skin_;
    const std::uint32_t bi = ebody[i];
    const std::size_t first = f.size();
    const std::size_t row0 = static_cast<std::size_t>(std::max(0, cx - 1)), row1 = static_cast<std::size_t>(std::min(nx_ - 1, cx + 1));
    if (skip_still && (bfix_[bi] & kFrozen)) {
      std::uint32_t movers = 0;
      for (int y = std::max(0, cy - 1); y <= std::min(ny_ - 1, cy + 1); ++y)
        for (std::size_t x = row0; x <= row1; ++x) movers += cell_free[static_cast<std::size_t>(y) * static_cast<std::size_t>(nx_) + x];
      if (movers == 0) return;
    }
    for (int y = std::max(0, cy - 1); y <= std::min(ny_ - 1, cy + 1); ++y) {
      const std::size_t c = static_cast<std::size_t>(y) * static_cast<std::size_t>(nx_);
      const std::uint32_t k0 = start[c + row0], k1 = start[c + row1 + 1];
      const std::size_t n0 = f.size();
      f.resize(n0 + (k1 - k0) + 8);
      const auto ii = static_cast<std::uint32_t>(i);
#ifdef REGOLITH_SCAN_CLONES
      if (v4) {
        f.resize(n0 + run_candidates_v4(run, k0, k1, ii, xi, yi, ri, bi, f.data() + n0));
        continue;
      }
#endif
      f.resize(n0 + run_candidates(run, k0, k1, ii, xi, yi, ri, bi, f.data() + n0));
    }
    if (any_frozen || any_bonds) {
      const bool frozen_i = bfix_[bi] & kFrozen;
      const auto gone = [&](std::uint32_t j) { return (frozen_i && (bfix_[ebody[j]] & kFrozen)) || bonded(bi, ebody[j]); };
      f.erase(std::remove_if(f.begin() + static_cast<std::ptrdiff_t>(first), f.end(), gone), f.end());
    }
  };
  // One scan per element: each chunk keeps its rows (sorted by j) until the list's size is
  // known. Row starts of the new disk-disk list (scratch: the list is grouped by element).
  std::vector<std::uint32_t>& row = count_;
  row.assign(ne + 1, 0);
  std::vector<std::vector<std::uint32_t>> found(chunk_count(ne));
  // Each chunk's rows sized up front from the old list's density (and the longest run a row
  // appends before it is filtered), so that they are not grown contact by contact: a rebuild
  // allocates its scratch once.
  const double per_element = ne > 0 ? static_cast<double>(old_dd) / static_cast<double>(ne) : 0.0;
  for_chunks(exec(), ne, [&](std::size_t k, std::size_t e0, std::size_t e1) {
    std::vector<std::uint32_t>& f = found[k];
    f.reserve(static_cast<std::size_t>(1.25 * per_element * static_cast<double>(e1 - e0)) + 1024);
    for (std::size_t i = e0; i < e1; ++i) {
      const std::size_t first = f.size();
      scan(i, f);
      std::sort(f.begin() + static_cast<std::ptrdiff_t>(first), f.end());
      row[i + 1] = static_cast<std::uint32_t>(f.size() - first);
    }
  });
  for (std::size_t i = 0; i < ne; ++i) row[i + 1] += row[i];
  const std::size_t n_dd = row[ne];

  // Disk-capsule candidates, in (element, capsule) order.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> caps;
  caps.reserve(old_a_.size() - old_dd + old_a_.size() / 64 + 64);  // about the old list's count, and some
  for (std::size_t k = 0; k < cp_r_.size(); ++k) {
    const double reach = cp_r_[k] + rmax + skin_cap_;
    const double x0 = std::min(cp_ax_[k], cp_bx_[k]) - reach, x1 = std::max(cp_ax_[k], cp_bx_[k]) + reach;
    const double y0 = std::min(cp_ay_[k], cp_by_[k]) - reach, y1 = std::max(cp_ay_[k], cp_by_[k]) + reach;
    const std::uint32_t c0 = cell_of(x0, y0), c1 = cell_of(x1, y1);
    const int cx0 = static_cast<int>(c0 % static_cast<std::uint32_t>(nx_)), cy0 = static_cast<int>(c0 / static_cast<std::uint32_t>(nx_));
    const int cx1 = static_cast<int>(c1 % static_cast<std::uint32_t>(nx_)), cy1 = static_cast<int>(c1 / static_cast<std::uint32_t>(nx_));
    for (int y = cy0; y <= cy1; ++y)
      for (int x = cx0; x <= cx1; ++x) {
        const std::size_t c = static_cast<std::size_t>(y) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(x);
        for (std::uint32_t q = cell_start_[c]; q < cell_start_[c + 1]; ++q) {
          const std::uint32_t e = cell_items_[q];
          if (ex_body_[e] == cp_body_[k] || bonded(ex_body_[e], cp_body_[k])) continue;
          if ((bfix_[ex_body_[e]] & kFrozen) && (bfix_[cp_body_[k]] & kFrozen)) continue;
          const double lim = disk[e].r + cp_r_[k] + skin_cap_;
          if (segment_dist2(disk[e].x, disk[e].y, cp_ax_[k], cp_ay_[k], cp_bx_[k], cp_by_[k]) < lim * lim)
            caps.push_back({e, static_cast<std::uint32_t>(k)});
        }
      }
  }
  std::sort(caps.begin(), caps.end());

  const std::size_t n = n_dd + caps.size();
  fit_keep(ct_a_, n);
  fit_keep(ct_b_, n);
  fit(ct_spring_, n, 0.0);
  if (rolling_on_) fit(ct_roll_, n, 0.0); else ct_roll_.clear();
  // Fill the disk-disk rows and carry history from the old rows.
  for_chunks(exec(), ne, [&](std::size_t k, std::size_t e0, std::size_t e1) {
    std::copy(found[k].begin(), found[k].end(), ct_b_.begin() + row[e0]);
    std::vector<std::uint32_t>().swap(found[k]);
    // The old disk-disk list is grouped by its first element too: the chunk's old rows start
    // where the first element's would, and each row ends where the next begins.
    const auto old_first = old_a_.begin(), old_last = old_a_.begin() + static_cast<std::ptrdiff_t>(old_dd);
    auto next = static_cast<std::size_t>(std::lower_bound(old_first, old_last, static_cast<std::uint32_t>(e0)) - old_first);
    for (std::size_t i = e0; i < e1; ++i) {
      const std::uint32_t w = row[i + 1];
      std::size_t o = next;
      while (next < old_dd && old_a_[next] == i) ++next;
      const std::size_t o_end = next;
      for (std::uint32_t c = row[i]; c < w; ++c) {
        ct_a_[c] = static_cast<std::uint32_t>(i);
        while (o < o_end && old_b_[o] < ct_b_[c]) ++o;
        if (o < o_end && old_b_[o] == ct_b_[c]) {
          ct_spring_[c] = old_spring_[o];
          if (rolling_on_ && !old_roll_.empty()) ct_roll_[c] = old_roll_[o];
        }
      }
    }
  });
  {
    std::size_t o = old_dd;
    const std::size_t o_end = old_a_.size();
    for (std::size_t q = 0; q < caps.size(); ++q) {
      const std::size_t c = n_dd + q;
      ct_a_[c] = caps[q].first;
      ct_b_[c] = caps[q].second;
      while (o < o_end && std::make_pair(old_a_[o], old_b_[o]) < caps[q]) ++o;
      if (o < o_end && old_a_[o] == caps[q].first && old_b_[o] == caps[q].second) {
        ct_spring_[c] = old_spring_[o];
        if (rolling_on_ && !old_roll_.empty()) ct_roll_[c] = old_roll_[o];
      }
    }
  }
  n_dd_ = n_dd;
  for (auto* v : {&old_a_, &old_b_}) std::vector<std::uint32_t>().swap(*v);
  for (auto* v : {&old_spring_, &old_roll_}) std::vector<double>().swap(*v);

  fit_keep(ct_pair_, n);
  fit_keep(ct_sqrt_meff_, n);
  refresh_effective_masses();
  index_scatter();
  contact_forces_kept_ = false;  // the list they belonged to is gone
  if (!keep_contact_forces_) std::vector<ContactOut>().swap(ct_out_);

  for (std::size_t e = 0; e < ne; ++e) ex_xref_[e] = disk[e].x, ex_yref_[e] = disk[e].y;
  for (std::size_t k = 0; k < cp_r_.size(); ++k) {
    cp_refx_[2 * k] = cp_ax_[k];
    cp_refy_[2 * k] = cp_ay_[k];
    cp_refx_[2 * k + 1] = cp_bx_[k];
    cp_refy_[2 * k + 1] = cp_by_[k];
  }
  // The grid and the counts are scratch of this rebuild alone.
  for (auto* v : {&cell_start_, &cell_items_, &count_}) std::vector<std::uint32_t>().swap(*v);
  need_rebuild_ = false;
  growth_ = 0;
  ++counters_.rebuilds;
}

void World::refresh_effective_masses() {
  // Per-contact constants: pair parameters and the effective mass for the dashpots
  // (a body whose translation is prescribed counts as infinitely heavy).
  const std::size_t n = ct_a_.size(), n_dd = n_dd_;
  const auto inv_eff = [&](std::uint32_t b) {
    return (bfix_[b] & (kFixVx | kFixVy)) == (kFixVx | kFixVy) ? 0.0 : binv_m_[b];
  };
  for_chunks(exec(), n, [&](std::size_t, std::size_t c0, std::size_t c1) {
    for (std::size_t c = c0; c < c1; ++c) {
      const std::uint32_t i = ct_a_[c];
      const bool cap = c >= n_dd;
      const std::uint32_t bi = ex_body_[i], bj = cap ? cp_body_[ct_b_[c]] : ex_body_[ct_b_[c]];
      const int mj = cap ? cp_mat_[ct_b_[c]] : ex_mat_[ct_b_[c]];
      ct_pair_[c] = static_cast<std::uint16_t>(materials_.pair_index(ex_mat_[i], mj));
      const double inv = inv_eff(bi) + inv_eff(bj);
      ct_sqrt_meff_[c] = inv > 0 ? std::sqrt(1.0 / inv) : 0.0;
    }
  });
}

void World::index_scatter() {
  // Which contact sides the force pass adds straight into their body's force, and which it
  // leaves in a slot for afterwards. A body's sum must run in contact order whatever the
  // thread count. The chunks of contacts (disk-disk, then disk-capsule) run concurrently, so
  // only the first chunk that touches a body adds into it directly: its terms come first in
  // contact order. Every later term goes to a slot, and slots are added, in order, once the
  // chunks are done. Slots are numbered in contact order, so each body's are ascending.
  const std::size_t n = ct_a_.size(), nb = bx_.size(), n_dd = n_dd_;
  const std::size_t chunks_dd = chunk_count(n_dd), chunks = chunks_dd + chunk_count(n - n_dd);
  constexpr std::uint32_t kNone = ~std::uint32_t{0};
  count_.assign(nb, kNone);  // first chunk that touches each body
  std::vector<std::uint32_t> later(nb, 0);  // slots per body
  fit_keep(ct_defer_, n);
  defer_base_.assign(chunks + 1, 0);
  const auto body_of = [&](std::size_t c, int k) {
    return k == 0 ? ex_body_[ct_a_[c]] : c >= n_dd ? cp_body_[ct_b_[c]] : ex_body_[ct_b_[c]];
  };
  for (std::size_t c = 0; c < n; ++c) {
    const auto chunk = static_cast<std::uint32_t>(c >= n_dd ? chunks_dd + (c - n_dd) / kChunk : c / kChunk);
    const std::uint32_t side[2] = {body_of(c, 0), body_of(c, 1)};
    std::uint8_t flags = 0;
    for (int k = 0; k < 2; ++k) {
      std::uint32_t& first = count_[side[k]];
      if (first == kNone) first = chunk;
      if (first != chunk) flags |= static_cast<std::uint8_t>(1u << k), ++later[side[k]], ++defer_base_[chunk + 1];
    }
    ct_defer_[c] = flags;
  }
  for (std::size_t k = 0; k < chunks; ++k) defer_base_[k + 1] += defer_base_[k];
  defer_body_.clear();
  defer_begin_.assign(1, 0);
  for (std::size_t b = 0; b < nb; ++b)
    if (later[b] > 0) {
      defer_body_.push_back(static_cast<std::uint32_t>(b));
      defer_begin_.push_back(defer_begin_.back() + later[b]);
    }
  // Each body's slots, in contact order: later[] becomes the body's next place in defer_slot_.
  const std::uint32_t n_slots = defer_base_[chunks];
  fit_keep(defer_slot_, n_slots);
  for (std::size_t k = 0; k < defer_body_.size(); ++k) later[defer_body_[k]] = defer_begin_[k];
  std::uint32_t slot = 0;
  for (std::size_t c = 0; c < n; ++c) {
    for (int k = 0; k < 2; ++k)
      if (ct_defer_[c] & (1u << k)) defer_slot_[later[body_of(c, k)]++] = slot++;
  }
  fit_keep(slot_, 3 * static_cast<std::size_t>(n_slots));
  std::vector<std::uint32_t>().swap(count_);
}

std::vector<std::pair<int, int>> World::neighbour_pairs() const {
  std::vector<std::pair<int, int>> out;
  for (std::size_t c = 0; c < n_dd_; ++c) out.push_back({static_cast<int>(ct_a_[c]), static_cast<int>(ct_b_[c])});
  return out;
}

std::vector<std::pair<int, int>> World::brute_force_pairs() const {
  std::vector<std::pair<int, int>> out;
  const std::size_t ne = disk_.size();
  for (std::size_t i = 0; i < ne; ++i)
    for (std::size_t j = i + 1; j < ne; ++j) {
      if (ex_body_[i] == ex_body_[j] || bonded(ex_body_[i], ex_body_[j])) continue;
      if ((bfix_[ex_body_[i]] & kFrozen) && (bfix_[ex_body_[j]] & kFrozen)) continue;
      const DiskRecord &a = disk_[i], &b = disk_[j];
      const double dx = b.x - a.x, dy = b.y - a.y, reach = a.r + b.r + skin_;
      if (dx * dx + dy * dy < reach * reach) out.push_back({static_cast<int>(i), static_cast<int>(j)});
    }
  return out;
}

}  // namespace dem
