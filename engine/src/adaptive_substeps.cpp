// Adaptive substeps (SolverSettings::maxSubstepFactor): a step that ends too strained is taken
// again from its start at more substeps, and a raised step may not add energy.
#include <Eigen/LU>

#include <algorithm>
#include <cstring>

#include "engine/src/world_internal.hpp"
#include "systems/stretch_system.hpp"

namespace crease {

// The adaptive substeps' measure: max |L'/L - 1| over rigid edges with a free end
// (compliant edges stretch by design, unless plain PBD solves them rigid; an edge between
// two pinned or driven particles is not the solver's to hold). A maximum per block of edges,
// then over the blocks (NaN wins): the same value at any thread count.
static float maxEdgeStrain(WorldState& w) {
  constexpr size_t kEdgesPerBlock = 4096;
  const EdgeStore& es = w.edges;
  const size_t blocks = (es.size() + kEdgesPerBlock - 1) / kEdgesPerBlock;
  w.strainScratch.assign(blocks, 0.0f);
  const ParticleStore& ps = w.particles;
  const bool rigid = w.solver.method == SolverMethod::kPbd;
  const auto measure = [&](size_t firstBlock, size_t lastBlock) {
    for (size_t k = firstBlock; k < lastBlock; ++k)
      w.strainScratch[k] = maxStrainOf(es, ps, k * kEdgesPerBlock, std::min(es.size(), (k + 1) * kEdgesPerBlock), rigid);
  };
  if (es.size() < WorldState::kParallelThreshold)
    measure(0, blocks);
  else
    parallelBlocks(w, 0, blocks, 1, measure);
  float worst = 0;
  for (float s : w.strainScratch)
    if (!(s <= worst)) worst = s;
  return worst;
}

// The step's starting state into w.stepStart, and back: adaptive substeps take a step again
// from it when it ends too strained. Byte copies of the snapshot's arrays but the keyframes,
// which no step changes (the buffer keeps its capacity: no allocation after the first step).
static void saveStepStart(WorldState& w) {
  w.stepStart.clear();
  const auto append = [&](const void* p, size_t n) {
    const size_t at = w.stepStart.size();
    w.stepStart.resize(at + n);
    if (n) std::memcpy(w.stepStart.data() + at, p, n);
  };
  append(&w.time, sizeof w.time);
  const auto array = [&](const auto& v) { append(v.data(), v.size() * sizeof(v[0])); };
  forEachDynamicArray(w, array, [](const auto&) {});
}

static void restoreStepStart(WorldState& w) {
  size_t at = 0;
  const auto take = [&](void* p, size_t n) {
    if (n) std::memcpy(p, w.stepStart.data() + at, n);
    at += n;
  };
  take(&w.time, sizeof w.time);
  const auto array = [&](auto&& v) { take(v.data(), v.size() * sizeof(v[0])); };
  forEachDynamicArray(w, array, [](const auto&) {});
}

// A step with adaptive substeps (SolverSettings); returns the count it took, and the profile
// sums every try. The step is taken at the count the last one settled on; if it ends
// strained past the limit, it is taken again from its start with twice the substeps, up to
// the most, for as long as doubling cuts the strain by a tenth or more; where a doubling
// stops helping and no driver moves, the most is tried once (below). A strain that finer
// steps do not reduce (a handle pulling the sheet beyond its reach) is not the time step's,
// and finer steps only shake it harder: the step is taken once more at the count that did as
// well, and the steps after it hold that count, trying no more, until one ends under the
// limit. A step under a quarter of the limit lets the next take half.

// Do keyframes move anything between t0 and t1 (the offsets at the ends differ, or a key in
// between leaves them)?
static bool keysMove(const std::vector<KeyframeF>& keys, double t0, double t1) {
  const Vec3f start = evaluateKeys(keys, t0);
  if (evaluateKeys(keys, t1) != start) return true;
  return std::any_of(keys.begin(), keys.end(), [&](const KeyframeF& k) { return k.time > t0 && k.time < t1 && k.offset != start; });
}

// Does a handle or a box move between t0 and t1? Only a moving driver can put energy into a
// scene: gravity, pins, static boxes, friction and a resting handle that lets go add none.
static bool driversMove(const WorldState& w, double t0, double t1) {
  for (const HandleState& h : w.handles)
    if (h.driving && keysMove(h.keys, t0, std::min(t1, h.release))) return true;
  for (const BoxRecord& b : w.boxRecords)
    if (keysMove(b.keys, t0, t1)) return true;
  return false;
}

// A sheet's kinetic, gravitational and compliant edges' stretch energy (J), summed in double
// in a fixed order. A handle's particles count with the masses it gives back when it lets go,
// held or not, so the sum covers the same particles at a step's start and end whenever the
// handle lets go. Plain PBD projects every edge whole, whatever its compliance: its edges store
// nothing. Bending energy is left out: the quadratic model's bending vector grows with
// in-plane strain too, and a strained sheet reads as holding hundreds of times its
// mechanical energy there, which a bound that counted it would let the snap turn into motion.
static double boundedEnergy(const WorldState& w, const SheetRecord& sheet) {
  const ParticleStore& ps = w.particles;
  const uint32_t begin = sheet.particleBegin, end = sheet.particleBegin + sheet.particleCount;
  const Vec3d g = w.gravity.cast<double>();
  double e = 0;
  const auto add = [&](uint32_t i, float inverseMass) {
    e += (0.5 * ps.velocity[i].cast<double>().squaredNorm() - ps.position[i].cast<double>().dot(g)) / double(inverseMass);
  };
  for (uint32_t i = begin; i < end; ++i)
    if (ps.inverseMass(i) > 0) add(i, ps.inverseMass(i));
  for (const HandleState& h : w.handles)
    if (h.driving)
      for (size_t k = 0; k < h.particles.size(); ++k)
        if (h.particles[k] >= begin && h.particles[k] < end && h.releasedInverseMass[k] > 0)
          add(h.particles[k], h.releasedInverseMass[k]);
  if (w.solver.method == SolverMethod::kPbd || !w.edges.compliant()) return e;
  for (size_t k = 0; k < w.edges.size(); ++k) {
    const auto [a, b] = w.edges.particles[k];
    if (a < begin || a >= end || !(w.edges.compliance[k] > 0)) continue;
    const double stretch = (ps.position[a].cast<double>() - ps.position[b].cast<double>()).norm() - w.edges.restLength[k];
    e += 0.5 * stretch * stretch / double(w.edges.compliance[k]);
  }
  return e;
}

static void saveStepStartEnergy(WorldState& w) {
  w.stepStartEnergy.resize(w.sheets.size());
  for (size_t k = 0; k < w.sheets.size(); ++k) w.stepStartEnergy[k] = boundedEnergy(w, w.sheets[k]);
}

// A finer solve holds the edges closer to their length than the coarser one before it, so the
// sag a coarser step left snaps back: motion no force put in. A step above the set count with no
// driver moving may not leave a sheet with more energy than it started with: its free
// particles' deformation velocities are scaled down until it does not. A free sheet keeps its
// rigid motion (centre of mass velocity and spin, omega = I^-1 L: the snap conserves momentum);
// a held sheet's momentum is the pins', and all its motion is scaled. Where stopping the
// deformation is not enough and the sheet touched a box, which can change its momentum, its
// rigid motion is scaled by what is left.
static void boundRaisedStepEnergy(WorldState& w) {
  ParticleStore& ps = w.particles;
  for (size_t k = 0; k < w.sheets.size(); ++k) {
    const SheetRecord& sheet = w.sheets[k];
    const double excess = boundedEnergy(w, sheet) - w.stepStartEnergy[k];
    if (!(excess > 0)) continue;
    const uint32_t begin = sheet.particleBegin, end = sheet.particleBegin + sheet.particleCount;
    double mass = 0;
    bool held = false;
    Vec3d centre = Vec3d::Zero(), momentum = Vec3d::Zero();
    for (uint32_t i = begin; i < end; ++i) {
      if (!(ps.inverseMass(i) > 0)) {
        held = true;
        continue;
      }
      const double m = 1.0 / double(ps.inverseMass(i));
      mass += m;
      centre += m * ps.position[i].cast<double>();
      momentum += m * ps.velocity[i].cast<double>();
    }
    if (!(mass > 0)) continue;
    if (held) momentum.setZero();
    centre /= mass;
    const Vec3d velocity = momentum / mass;
    Vec3d spin = Vec3d::Zero();  // angular momentum about the centre
    Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
    double kinetic = 0;
    for (uint32_t i = begin; i < end; ++i) {
      if (!(ps.inverseMass(i) > 0)) continue;
      const double m = 1.0 / double(ps.inverseMass(i));
      const Vec3d r = ps.position[i].cast<double>() - centre, v = ps.velocity[i].cast<double>();
      kinetic += 0.5 * m * v.squaredNorm();
      if (held) continue;
      spin += m * r.cross(v);
      inertia += m * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
    }
    // A sheet too thin in some direction to spin about it (a line of free particles) keeps
    // only its centre's motion.
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(inertia);
    const Vec3d omega = !held && lu.rank() == 3 ? Vec3d(lu.solve(spin)) : Vec3d::Zero();
    const double rigidKinetic = 0.5 * mass * velocity.squaredNorm() + 0.5 * omega.dot(spin);
    const double deformation = kinetic - rigidKinetic;
    const double scale = deformation > excess ? std::sqrt((deformation - excess) / deformation) : 0.0;
    const double left = excess - deformation;  // over what stopping the deformation removes
    double rigidScale = 1.0;
    if (left > 0 && k < w.touchedBox.size() && w.touchedBox[k])
      rigidScale = rigidKinetic > left ? std::sqrt((rigidKinetic - left) / rigidKinetic) : 0.0;
    for (uint32_t i = begin; i < end; ++i) {
      if (!(ps.inverseMass(i) > 0)) continue;
      const Vec3d rigid = velocity + omega.cross(ps.position[i].cast<double>() - centre);
      ps.velocity[i] = (rigidScale * rigid + scale * (ps.velocity[i].cast<double>() - rigid)).cast<float>();
    }
    w.profile.energyBounded = true;
  }
}

int adaptiveStep(WorldState& w, float dt) {
  const SolverSettings& solver = w.solver;
  const int most = int(std::min<int64_t>(int64_t(solver.substeps) * solver.maxSubstepFactor, INT32_MAX));
  int n = std::clamp(w.substepsNow, solver.substeps, most);
  const auto take = [&] {
    w.touchedBox.assign(w.sheets.size(), 0);
    for (int s = 0; s < n; ++s) substep(w, dt / float(n));
    return maxEdgeStrain(w);
  };
  const bool closed = !driversMove(w, w.time, w.time + dt);
  bool startEnergySaved = closed && n > solver.substeps;
  if (startEnergySaved) saveStepStartEnergy(w);
  saveStepStart(w);
  float strain = take();
  const float first = strain;
  const auto retry = [&] {
    restoreStepStart(w);
    ++w.profile.retries;
    if (closed && !startEnergySaved) {
      saveStepStartEnergy(w);
      startEnergySaved = true;
    }
  };
  for (float before = INFINITY; !(strain <= solver.strainLimit) && !w.substepsHeld && n < most;) {
    retry();
    if (strain > 0.9f * before) {  // doubling cut the strain by under a tenth
      const int previous = n / 2;
      // An impact converges slowly at first (a sheet dropped on a post: 2 substeps cut its
      // strain 2% below 1, 16 cut it 70%), so the most is tried once before giving up; but
      // only where no driver moves and the energy bound holds what the raise would add (a
      // handle pulling a sheet beyond reach gains energy at the most: 3 of the 200 random
      // scenes gained more than the stress suite allows).
      if (closed) {
        n = most;
        strain = take();
        if (strain <= 0.9f * first) break;
        retry();
      }
      n = previous;  // no count helps: back to the one that did as well, and hold it
      w.substepsHeld = 1;
      strain = take();
      break;
    }
    before = strain;
    n = int(std::min<int64_t>(2 * int64_t(n), most));
    strain = take();
  }
  if (closed && n > solver.substeps) boundRaisedStepEnergy(w);
  if (strain <= solver.strainLimit) w.substepsHeld = 0;
  w.substepsNow = strain < 0.25f * solver.strainLimit ? std::max(n / 2, solver.substeps) : n;
  return n;
}

}  // namespace crease
