// The bed scene: GSD sampling by mass, shape templates and their figures, the five-step
// generation, its key and its bytes.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "dem/mass_properties.hpp"
#include "dem/scenes/bed.hpp"
#include "dem/scenes/grains.hpp"
#include "runner/tbb_executor.hpp"

namespace dem::scenes {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Gsd, InterpolatesTheCurveAndItsInverse) {
  const Gsd g = Gsd::li2010_scaled();
  EXPECT_DOUBLE_EQ(g.mass_fraction_passing(0.5e-3), 0.0);
  EXPECT_DOUBLE_EQ(g.mass_fraction_passing(1.0e-3), 0.45);
  EXPECT_NEAR(g.mass_fraction_passing(1.2e-3), 0.60, 1e-12);  // halfway from 45 % to 75 %
  EXPECT_DOUBLE_EQ(g.mass_fraction_passing(3e-3), 1.0);
  for (double p : {0.1, 0.45, 0.6, 0.9}) EXPECT_NEAR(g.mass_fraction_passing(g.diameter_at(p)), p, 1e-12);
}

TEST(Gsd, RejectsCurvesThatAreNotDistributions) {
  EXPECT_THROW(Gsd({{1e-3, 0}}), std::invalid_argument);
  EXPECT_THROW(Gsd({{1e-3, 0}, {0.5e-3, 100}}), std::invalid_argument);   // diameters must increase
  EXPECT_THROW(Gsd({{1e-3, 0}, {2e-3, 60}, {3e-3, 50}}), std::invalid_argument);
  EXPECT_THROW(Gsd({{1e-3, 10}, {2e-3, 100}}), std::invalid_argument);    // must start at 0 %
  EXPECT_THROW(Gsd({{1e-3, 0}, {2e-3, 90}}), std::invalid_argument);      // must end at 100 %
  try {
    Gsd({{1e-3, 0}, {-2e-3, 100}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("point 2"), std::string::npos) << e.what();
  }
}

// Sampled by mass: the mass-weighted distribution of many draws is the curve (KS distance
// of n independent draws ~ 1/sqrt(n_eff)); weighted by count it is not.
TEST(Gsd, SamplingMatchesTheCurveByMassNotByCount) {
  const Gsd g = Gsd::li2010_scaled();
  for (int k : {2, 3}) {
    Random rng(7);
    std::vector<double> d, mass, ones;
    for (int i = 0; i < 40000; ++i) {
      d.push_back(g.sample(rng, k));
      mass.push_back(std::pow(d.back(), k));
      ones.push_back(1.0);
    }
    EXPECT_LT(ks_distance(g, d, mass), 0.015) << "mass exponent " << k;
    EXPECT_GT(ks_distance(g, d, ones), 0.1) << "by count it must differ";
  }
}

TEST(Shapes, PerimeterOfDiskUnionsMatchesClosedForms) {
  const Disk one[] = {{0, 0, 2.0}};
  EXPECT_NEAR(union_perimeter(one), 4 * kPi, 1e-12);
  // Two unit disks at distance d: each keeps the arc outside the other, 2 (pi - acos(d/2)).
  const double dist = 1.2;
  const Disk two[] = {{0, 0, 1}, {dist, 0, 1}};
  EXPECT_NEAR(union_perimeter(two), 2 * 2 * (kPi - std::acos(dist / 2)), 1e-12);
  const Disk nested[] = {{0, 0, 1}, {0.2, 0, 0.5}};
  EXPECT_NEAR(union_perimeter(nested), 2 * kPi, 1e-12);
}

TEST(Shapes, BuiltInTemplatesHaveTheAdvertisedFigures) {
  const std::vector<ShapeTemplate> all = builtin_shapes();
  ASSERT_EQ(all.size(), 4u);
  for (std::size_t k = 0; k < all.size(); ++k) {
    EXPECT_EQ(all[k].lobes.size(), k + 1);
    const ShapeFigures f = shape_figures(all[k]);
    EXPECT_GE(f.aspect_ratio, 1.0) << all[k].name;
    EXPECT_LE(f.aspect_ratio, 1.6) << all[k].name;
    EXPECT_NEAR(f.equivalent_radius, std::sqrt(f.area / kPi), 1e-15);
  }
  // lobe2: two lobes opposite reach 0.45 + 0.55 = 1 each way; across, the centre disk 0.64.
  EXPECT_NEAR(shape_figures(builtin_shape("lobe2")).aspect_ratio, 2.0 / (2 * 0.64), 1e-6);
  // A disk: aspect 1, and the fractal dimension of a circle 100 px across, 2 ln(P/4)/ln(A).
  const ShapeFigures disk = shape_figures(disk_shape());
  EXPECT_NEAR(disk.aspect_ratio, 1.0, 1e-12);
  EXPECT_NEAR(disk.fractal_dimension, 2 * std::log(kPi * 100 / 4) / std::log(kPi * 50 * 50), 1e-12);
  EXPECT_THROW(builtin_shape("lobe9"), std::invalid_argument);
}

TEST(Shapes, TemplateDisksScaleAndTurn) {
  const ShapeTemplate t = builtin_shape("lobe1");
  const std::vector<Disk> d = shape_disks(t, 2e-3, 1.0, 2.0, kPi / 2);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_NEAR(d[0].r, 0.7 * 2e-3, 1e-18);
  EXPECT_NEAR(d[1].x, 1.0, 1e-15);  // the lobe at 0 deg turned to 90 deg
  EXPECT_NEAR(d[1].y, 2.0 + 0.45 * 2e-3, 1e-15);
  // The union area scales with the envelope radius squared.
  EXPECT_NEAR(union_area_moments(d).area, shape_figures(t).area * 4e-6, 1e-15);
}

TEST(Shapes, BadTemplatesAreRefusedWithTheLobeNamed) {
  ShapeTemplate t{"mine", 0.6, {{0, 0.3, 0.5}, {90, 0.8, 0.4}}};
  try {
    validate(t);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("angular disk 2"), std::string::npos) << e.what();
  }
  t.lobes = {{0, 1.0, 0.3}};  // inside the envelope? no: 1.0 + 0.3 > 1
  EXPECT_THROW(validate(t), std::invalid_argument);
  t.lobes = {{0, 0.65, 0.04}};  // does not reach the centre disk: 0.65 >= 0.6 + 0.04
  EXPECT_THROW(validate(t), std::invalid_argument);
}

BedSpec small_bed(ShapeModel model) {
  BedSpec s;
  s.length = 0.04;
  s.depth = 0.015;
  s.headroom = 0.02;
  s.shape_model = model;
  return s;
}

TEST(Bed, KeyCoversEverythingThatShapesTheBed) {
  const BedSpec a = small_bed(ShapeModel::clump);
  EXPECT_EQ(bed_key(a), bed_key(small_bed(ShapeModel::clump)));
  EXPECT_EQ(bed_key(a).size(), 16u);
  std::vector<BedSpec> changed(8, a);
  changed[0].seed = 2;
  changed[1].gravity = 1.63;
  changed[2].grain.friction = 0.3;
  changed[3].shapes.pop_back();
  changed[4].gsd = Gsd::uniform(0.5e-3, 2e-3);
  changed[5].grading_bottom = 1.5;
  changed[6].shape_model = ShapeModel::disk;
  changed[7].mass_model = MassModel::sphere;
  for (const BedSpec& c : changed) EXPECT_NE(bed_key(c), bed_key(a)) << bed_canonical(c);
}

TEST(Bed, SpecErrorsNameTheField) {
  BedSpec s = small_bed(ShapeModel::clump);
  s.pack_fraction = 0.95;
  try {
    validate(s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pack_fraction"), std::string::npos) << e.what();
  }
  s = small_bed(ShapeModel::clump);
  s.depth = -1;
  EXPECT_THROW(validate(s), std::invalid_argument);
}

// A disk bed of ~1,500 grains: settles, packs like a dense random disk packing, matches
// its GSD by mass, and is the same bed, bit for bit, from its bytes and from a second run.
TEST(Bed, DiskBedSettlesDenselyAndMatchesItsGsd) {
  BedSpec s = small_bed(ShapeModel::disk);
  s.length = 0.06;
  s.depth = 0.02;
  runner::TbbExecutor ex(2);
  const Bed bed = generate_bed(s, &ex);
  const BedStats& st = bed.stats;
  EXPECT_TRUE(st.settled) << "kinetic " << st.kinetic_ratio << " unbalanced " << st.unbalanced_ratio;
  EXPECT_GT(st.grains, 1000);
  EXPECT_LT(st.gsd_ks, 0.05);
  EXPECT_GT(st.packing_fraction, 0.78);
  EXPECT_LT(st.packing_fraction, 0.87);
  EXPECT_GT(st.coordination, 3.0);
  EXPECT_LT(st.coordination, 4.5);
  EXPECT_GT(st.surface_y, 0.8 * s.depth);
  EXPECT_LT(st.surface_y, 1.05 * s.depth);
  const Bed back = Bed::load(bed.save());
  EXPECT_EQ(back.key, bed.key);
  EXPECT_EQ(back.world, bed.world);
  EXPECT_EQ(back.stats.settle_steps, st.settle_steps);
  World w = World::load(back.world);
  EXPECT_EQ(w.body_count(), st.grains + Bed::kFirstGrain);
}

TEST(Bed, ClumpBedIsReproducibleToTheBit) {
  const BedSpec s = small_bed(ShapeModel::clump);
  runner::TbbExecutor one(1), two(2);
  const Bed a = generate_bed(s, &one);
  const Bed b = generate_bed(s, &two);
  EXPECT_TRUE(a.stats.settled) << a.stats.kinetic_ratio << " " << a.stats.unbalanced_ratio;
  EXPECT_EQ(a.world, b.world) << "the bed depends on the thread count";
  EXPECT_GT(a.stats.elements, 2 * a.stats.grains);  // clumps of 2-5 disks
  EXPECT_GT(a.stats.coordination, 2.5);
  std::vector<std::uint8_t> bytes = a.save();
  bytes[3] ^= 1;
  EXPECT_THROW(Bed::load(bytes), std::runtime_error);
}

// The packing is geometry: it runs at its own step whatever step the soil is given, so a
// small dt_safety packs as the default does (it used to grow the grains four times faster in
// time at 0.05, and the bed jammed) and then settles at its own step.
TEST(Bed, PackingDoesNotDependOnTheSoilsStep) {
  BedSpec a = small_bed(ShapeModel::disk), b = a;
  b.dt_safety = 0.05;
  runner::TbbExecutor ex(2);
  const Bed fine = generate_bed(b, &ex);
  const Bed normal = generate_bed(a, &ex);
  EXPECT_TRUE(fine.stats.settled) << fine.stats.kinetic_ratio << " " << fine.stats.unbalanced_ratio;
  EXPECT_EQ(fine.stats.pack_steps, normal.stats.pack_steps);
  EXPECT_NEAR(fine.stats.dt, 0.25 * normal.stats.dt, 1e-12 * normal.stats.dt);  // the soil's own step
  EXPECT_NE(bed_key(a), bed_key(b));
  EXPECT_EQ(bed_canonical(a).find("pack_dt_safety"), std::string::npos);  // default beds keep their key
}

// Grading with depth: fine at the surface, coarse at the bottom, and still the GSD by mass
// once each size is divided by its multiplier.
TEST(Bed, GradingMakesTheBottomCoarser) {
  BedSpec s = small_bed(ShapeModel::disk);
  s.grading_surface = 0.8;
  s.grading_bottom = 1.6;
  runner::TbbExecutor ex(2);
  const Bed bed = generate_bed(s, &ex);
  World w = World::load(bed.world);
  const auto y = w.body_y(), m = w.body_mass();
  double top = 0, bottom = 0;
  int nt = 0, nb = 0;
  for (std::size_t b = Bed::kFirstGrain; b < m.size(); ++b) {
    const double d = 2 * std::sqrt(m[b] / (kPi * s.grain.density));
    if (y[b] > 0.66 * bed.stats.surface_y) top += d, ++nt;
    if (y[b] < 0.33 * bed.stats.surface_y) bottom += d, ++nb;
  }
  ASSERT_GT(nt, 20);
  ASSERT_GT(nb, 20);
  // Multipliers average about 0.93 over the top third and 1.47 over the bottom third.
  EXPECT_GT(bottom / nb, 1.3 * top / nt);
  EXPECT_LT(bed.stats.gsd_ks, 0.08);
}

// A bed of given disks (`regolith bed import`, `--bed-csv`): a settled bed exported disk by
// disk and imported again is the same bed. It is at rest under the same law, so it settles in
// a few checks and keeps its surface, packing and contacts; its bin and GSD come from the
// grains; its key follows every bit of them.
TEST(Bed, GivenDisksOfASettledBedSettleAsTheyAre) {
  BedSpec s = small_bed(ShapeModel::disk);
  s.length = 0.025;
  s.depth = 0.01;
  runner::TbbExecutor ex(2);
  const Bed original = generate_bed(s, &ex);
  ASSERT_TRUE(original.stats.settled);
  std::vector<GivenDisk> disks = bed_disks(World::load(original.world));
  ASSERT_EQ(static_cast<int>(disks.size()), original.stats.grains);
  for (GivenDisk& d : disks) d.x += 0.5, d.y -= 0.25;  // another code's frame: the bin moves to (0, 0)
  const BedSpec given = given_bed_spec(disks, s);
  ASSERT_TRUE(given.given);
  EXPECT_EQ(given.shape_model, ShapeModel::disk);
  const DiskBox box = bounding_box(disks);
  EXPECT_DOUBLE_EQ(given.length, box.x1 - box.x0);
  EXPECT_DOUBLE_EQ(given.depth, box.y1 - box.y0);
  EXPECT_NEAR(given.length, s.length, 1e-6);  // the original walls, to the grains' overlaps with them
  // The GSD is the grains' own: the original curve, sampled, to within its 5 % steps.
  EXPECT_NEAR(given.gsd.diameter_at(0.5), s.gsd.diameter_at(0.5), 0.1 * s.gsd.diameter_at(0.5));

  const Bed again = generate_bed(given, &ex);
  const BedStats& a = again.stats;
  EXPECT_TRUE(a.settled);
  // At rest within a few checks (the walls stand at the box now, not where the grains pressed
  // into them: a nanometre's release), a tenth of what settling the packed bed took or less.
  EXPECT_LE(a.settle_steps, original.stats.settle_steps / 10) << original.stats.settle_steps;
  EXPECT_EQ(a.grains, original.stats.grains);
  EXPECT_EQ(a.pack_steps, 0);
  EXPECT_LT(a.gsd_ks, 0.05);  // against its own curve: the table's 5 % steps
  EXPECT_NEAR(a.surface_y, original.stats.surface_y, 1e-3 * original.stats.surface_y);
  EXPECT_NEAR(a.packing_fraction, original.stats.packing_fraction, 0.01);
  EXPECT_NEAR(a.coordination, original.stats.coordination, 0.1);
  const World w = World::load(again.world);
  EXPECT_EQ(w.body_count(), a.grains + Bed::kFirstGrain);

  // The key: the same disks give the same bed; one disk moved by a picometre another.
  EXPECT_EQ(bed_key(given_bed_spec(disks, s)), bed_key(given));
  EXPECT_NE(bed_key(given), bed_key(s));
  std::vector<GivenDisk> moved = disks;
  moved[7].x += 1e-12;
  EXPECT_NE(bed_key(given_bed_spec(moved, s)), bed_key(given));
  // Clumps: disks sharing an id are one grain.
  std::vector<GivenDisk> pairs = disks;
  for (std::size_t k = 0; k < pairs.size(); ++k) pairs[k].body = static_cast<std::int64_t>(k / 2);
  EXPECT_EQ(given_bed_spec(pairs, s).shape_model, ShapeModel::clump);
  // A bad disk is named.
  std::vector<GivenDisk> bad = disks;
  bad[1].r = 0;
  try {
    given_bed_spec(bad, s);
    ADD_FAILURE() << "a radius of 0 was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("disk 2 "), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dem::scenes
