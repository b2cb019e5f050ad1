// The joint magnitude-and-dip fit (src/gravity_fit.h, issue 13) against the
// magnitude-only fit, at the thesis's example size. Issue 13's target: the joint fit of
// 14,326 samples <= 2x the magnitude-only fit's time, in one benchmark run (met since
// the chunked cost, src/gravity_fit_cost.h: docs/gravity.md, "Benchmark").
//  - BM_MagnitudeOnlyFit/14326: fit() (algebraic start, refinement, covariance).
//  - BM_JointFit/14326: fit_with_gravity() alone, from the refinement's ellipsoid (the
//    pipeline runs it after the magnitude-only fit, whose result is its start).
// Both on the same log: poses at rest over the sphere (kTumble) with accelerometer and
// gyroscope, so that every sample is static and the joint fit does its full work (the
// noise is given: independent poses defeat the second-difference estimate).
//  - BM_FitLevelLog/0 and /1: fit(const Samples&) on a level log (the level vehicle
//    turning in place, tilts within +-25 deg, 14,326 samples at 100 Hz) without and with
//    its accelerometer: the whole pipeline, whose joint stage (src/gravity_choice.h)
//    runs after the magnitude-only fit, with the direction balance and the time-block
//    sandwich, the noise estimated from the log.
// Run: build/release/bench/gravity_benchmark --benchmark_repetitions=5
//        --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "algebraic_fit.h"
#include "gravity_fit.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"
#include "refine.h"
#include "support/inertial_log.h"

namespace {

magcal::Simulation simulated(std::int64_t samples) {
  magcal::SimulationOptions options;
  options.truth = magcal::thesis_truth();
  options.trajectory = magcal::Trajectory::kTumble;
  options.inertial = true;
  options.samples = samples;
  options.seed = 1;
  return magcal::simulate(options);
}

void BM_MagnitudeOnlyFit(benchmark::State& state) {
  const Eigen::Matrix3Xd raw = simulated(state.range(0)).raw;
  for (auto _ : state) {
    const magcal::FitSummary summary = magcal::fit(raw, magcal::FitOptions());
    if (!summary.ok()) state.SkipWithError(summary.message.c_str());
    benchmark::DoNotOptimize(summary.calibration.soft_iron.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_MagnitudeOnlyFit)->Arg(14326)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_JointFit(benchmark::State& state) {
  namespace internal = magcal::internal;
  const magcal::Simulation sim = simulated(state.range(0));
  const internal::AlgebraicFit start =
      internal::algebraic_fit(sim.raw, magcal::Model::kSymmetric);
  const internal::RefineResult refined =
      internal::refine(sim.raw, start, internal::RefineOptions());
  if (!refined.success) state.SkipWithError(refined.message.c_str());
  const Eigen::VectorXd weights = Eigen::VectorXd::Ones(sim.raw.cols());
  internal::GravityFitOptions options;
  options.mag_noise_sigma = 0.3;  // the simulator's defaults
  options.accel_noise_mps2 = 0.03;
  for (auto _ : state) {
    const internal::GravityFitResult fit = internal::fit_with_gravity(
        sim.raw, sim.accel_mps2, sim.gyro_radps, weights, refined.ellipsoid, options);
    if (!fit.ok()) state.SkipWithError(fit.message.c_str());
    benchmark::DoNotOptimize(fit.soft_iron.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_JointFit)->Arg(14326)->Unit(benchmark::kMillisecond)->UseRealTime();

// The level log as fit(const Samples&) reads it.
magcal::Samples level_log(std::int64_t samples) {
  magcal::SimulationOptions options;
  options.truth = magcal::thesis_truth();
  options.trajectory = magcal::Trajectory::kLevelVehicle;
  options.max_tilt_deg = 25.0;
  options.inertial = true;
  options.vehicle_speed_mps = 0.0;
  options.lever_arm_m = Eigen::Vector3d::Zero();
  options.samples = samples;
  options.seed = 1;
  const magcal::Simulation sim = magcal::simulate(options);
  return magcal::test_support::inertial_log(sim.raw, sim.accel_mps2, sim.gyro_radps,
                                            sim.time_s);
}

void BM_FitLevelLog(benchmark::State& state) {
  const magcal::Samples log = level_log(14326);
  magcal::FitOptions options;
  options.accelerometer.use = state.range(0) != 0;
  for (auto _ : state) {
    const magcal::FitSummary summary = magcal::fit(log, options);
    if (options.accelerometer.use && !summary.gravity.used)
      state.SkipWithError(summary.gravity.reason.c_str());
    benchmark::DoNotOptimize(summary.calibration.soft_iron.data());
  }
  state.SetItemsProcessed(state.iterations() * log.raw.cols());
}
BENCHMARK(BM_FitLevelLog)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
