// Issue 12's table on the BROAD trials with optical truth (tests/support/real_trial.h):
// for trials 02 and 21 and K distortion draws (S, b), each method calibrates the
// distorted magnetometer, and the table gives per method
//   - the heading error the calibration adds (deg RMS against the optical attitude):
//     mean, min and max over the draws;
//   - the predicted heading error the method reports (magcal only), mean over draws;
//   - the world spread (deg RMS of R(q) h about its mean, 3-D and heading), over all
//     samples with an optical attitude and over the slow ones (|gyro| <= --max-rate);
//     the true calibration's row is the floor the factory calibration sets;
//   - the fit's processor time (ms, mean, all threads) and how many draws the method
//   refused or could not fit;
//   - and a row for the optical reference (optical_reference()): how far the calibration
//     the optical attitude prefers lies from the factory's, the resolution of the
//     "truth" the heading errors are measured against.
// Exits 0 with a message when the real data (../shared/data/real) is absent.
//
// Run: build/release/bench/real_trials [--draws K] [--seed S] [--max-rate R]
//                                       [--data-dir DIR]
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "support/peer_fits.h"
#include "support/real_trial.h"

namespace {

using magcal::Calibration;
using magcal::test_support::BroadTrial;
using magcal::test_support::PeerFit;
using magcal::test_support::RealTrial;

struct Flags {
  int draws = 5;                // K distortion draws per trial
  std::uint64_t seed = 1;       // draw d uses seed + d (the same S, b for every method)
  double max_rate_radps = 0.5;  // slow samples for the second world-spread figure
  std::string data_dir;         // empty: the build's MAGCAL_REAL_DATA_DIR
};

int usage(const char* program, const std::string& error) {
  std::fprintf(stderr,
               "%s: %s\nusage: %s [--draws K] [--seed S] [--max-rate RAD_PER_S] "
               "[--data-dir DIR]\n",
               program, error.c_str(), program);
  return 2;
}

bool parse_flags(int argc, char** argv, Flags* flags, std::string* error) {
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      *error = "help";
      return false;
    }
    if (i + 1 >= argc) {
      *error = flag + " needs a value";
      return false;
    }
    const std::string value = argv[++i];
    char* end = nullptr;
    if (flag == "--draws") {
      const long draws = std::strtol(value.c_str(), &end, 10);
      if (*end != '\0' || draws < 1 || draws > 1000) {
        *error = "--draws: expected an integer from 1 to 1000, got '" + value + "'";
        return false;
      }
      flags->draws = static_cast<int>(draws);
    } else if (flag == "--seed") {
      flags->seed = std::strtoull(value.c_str(), &end, 10);
      if (*end != '\0' || value.empty() || value[0] == '-') {
        *error = "--seed: expected a non-negative integer, got '" + value + "'";
        return false;
      }
    } else if (flag == "--max-rate") {
      flags->max_rate_radps = std::strtod(value.c_str(), &end);
      if (*end != '\0' || !(flags->max_rate_radps > 0.0)) {
        *error = "--max-rate: expected a positive rate in rad/s, got '" + value + "'";
        return false;
      }
    } else if (flag == "--data-dir") {
      flags->data_dir = value;
    } else {
      *error = "unknown flag " + flag;
      return false;
    }
  }
  return true;
}

// One method's figures over the draws of one trial.
struct Tally {
  std::string method;
  std::vector<double> heading_deg;    // usable draws
  std::vector<double> predicted_deg;  // draws with a prediction
  double spread_all_deg[2] = {0.0, 0.0};
  double spread_slow_deg[2] = {0.0, 0.0};
  double milliseconds = 0.0;
  int draws = 0;
  int refused = 0;  // usable, but the method refuses it (magcal's verdict)
  int failed = 0;   // no usable calibration
  std::string last_message;
};

struct Method {
  const char* name;
  // On the distorted log (its magnetometer, accelerometer, gyroscope and time).
  std::function<PeerFit(const magcal::Samples&, std::uint64_t seed)> fit;
};

const std::vector<Method>& methods() {
  using namespace magcal::test_support;
  static const std::vector<Method> list = {
      {"algebraic",
       [](const magcal::Samples& log, std::uint64_t) { return algebraic_peer(log.raw); }},
      {"calibrated-space", [](const magcal::Samples& log,
                              std::uint64_t) { return calibrated_space_peer(log.raw); }},
      {"MotionCal-like",
       [](const magcal::Samples& log, std::uint64_t seed) {
         MotionCalOptions options;
         options.seed = seed;
         return motioncal_peer(log.raw, options);
       }},
      {"magcal, magnetometer only",
       [](const magcal::Samples& log, std::uint64_t) {
         return magcal_current_peer(log.raw);
       }},
      {"magcal (current: with the gyroscope)",
       [](const magcal::Samples& log, std::uint64_t) { return magcal_log_peer(log); }},
  };
  return list;
}

// The reference's own resolution: the calibration the optical attitude itself prefers,
// fitted by least squares to the world field the factory calibration sees on average,
// f0 = mean R_i m_true,i: min sum_i |A m_i - c - R_i^T f0|^2 over a general A and c, on
// the samples with an optical attitude. It is written as h = Q P (m - b) (A = Q P, its
// polar decomposition; b = A^-1 c), so that its alignment Q carries the rotation between
// the magnetometer's frame and the optical body's. Its heading difference from the
// factory calibration is how far two references that both claim to be the truth differ
// on this trial; it is not a peer (it sees the attitude) and magcal cannot reach it. On
// fast motion (trial 21) it also absorbs the optical-to-IMU timing error, and is no
// reference there.
Calibration optical_reference(const RealTrial& trial, const Eigen::Matrix3Xd& raw) {
  Eigen::Vector3d f0 = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < trial.size(); ++i) {
    if (trial.has_attitude[i]) f0 += trial.body_to_enu[i] * trial.mag_uT.col(i);
  }
  f0 /= static_cast<double>(trial.attitude_count());
  // Unknowns: A's rows (9), then c (3). Each sample gives three rows [m^T, -e_r^T].
  Eigen::Matrix<double, 12, 12> normal = Eigen::Matrix<double, 12, 12>::Zero();
  Eigen::Matrix<double, 12, 1> rhs = Eigen::Matrix<double, 12, 1>::Zero();
  for (Eigen::Index i = 0; i < trial.size(); ++i) {
    if (!trial.has_attitude[i]) continue;
    Eigen::Matrix<double, 3, 12> rows = Eigen::Matrix<double, 3, 12>::Zero();
    for (int r = 0; r < 3; ++r) {
      rows.block<1, 3>(r, 3 * r) = raw.col(i).transpose();
      rows(r, 9 + r) = -1.0;
    }
    normal += rows.transpose() * rows;
    rhs += rows.transpose() * (trial.body_to_enu[i].inverse() * f0);
  }
  const Eigen::Matrix<double, 12, 1> x = normal.ldlt().solve(rhs);
  Eigen::Matrix3d a;
  for (int r = 0; r < 3; ++r) a.row(r) = x.segment<3>(3 * r).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Calibration reference;
  reference.soft_iron =
      svd.matrixV() * svd.singularValues().asDiagonal() * svd.matrixV().transpose();
  reference.alignment = Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose());
  reference.offset = a.inverse() * x.tail<3>();
  reference.field_strength = f0.norm();
  return reference;
}

void add_spread(const RealTrial& trial, const Eigen::Matrix3Xd& raw,
                const Calibration& calibration, double max_rate, Tally* tally) {
  using magcal::test_support::world_spread_deg;
  const auto all = world_spread_deg(trial, raw, calibration);
  const auto slow = world_spread_deg(trial, raw, calibration, max_rate);
  tally->spread_all_deg[0] += all.direction_deg;
  tally->spread_all_deg[1] += all.heading_deg;
  tally->spread_slow_deg[0] += slow.direction_deg;
  tally->spread_slow_deg[1] += slow.heading_deg;
}

double mean(const std::vector<double>& values) {
  double sum = 0.0;
  for (double value : values) sum += value;
  return values.empty() ? std::nan("") : sum / static_cast<double>(values.size());
}

void print_row(const Tally& tally) {
  const int usable = static_cast<int>(tally.heading_deg.size());
  char heading[64] = "-", predicted[32] = "-", note[96] = "";
  if (usable > 0) {
    std::snprintf(heading, sizeof(heading), "%.2f | %.2f | %.2f", mean(tally.heading_deg),
                  *std::min_element(tally.heading_deg.begin(), tally.heading_deg.end()),
                  *std::max_element(tally.heading_deg.begin(), tally.heading_deg.end()));
  } else {
    std::snprintf(heading, sizeof(heading), "- | - | -");
  }
  if (!tally.predicted_deg.empty()) {
    std::snprintf(predicted, sizeof(predicted), "%.3f", mean(tally.predicted_deg));
  }
  if (tally.refused > 0 || tally.failed > 0) {
    std::snprintf(note, sizeof(note), "refused %d, failed %d of %d", tally.refused,
                  tally.failed, tally.draws);
  }
  const double n = usable > 0 ? usable : std::nan("");
  std::printf("| %s | %s | %s | %.2f / %.2f | %.2f / %.2f | %.1f | %s |\n",
              tally.method.c_str(), heading, predicted, tally.spread_all_deg[0] / n,
              tally.spread_all_deg[1] / n, tally.spread_slow_deg[0] / n,
              tally.spread_slow_deg[1] / n, tally.milliseconds / tally.draws, note);
}

// The table for one trial; false when it is absent (message printed).
bool run_trial(BroadTrial which, const Flags& flags) {
  using namespace magcal::test_support;
  RealTrial trial;
  const std::string path =
      (flags.data_dir.empty() ? real_data_dir() : std::filesystem::path(flags.data_dir)) /
      relative_path(which);
  const TrialLoad load = load_trial(path, &trial);
  if (load.status == TrialStatus::kAbsent) {
    std::printf("%s: real data not found at %s (../shared/data/real): skipped\n",
                to_string(which), path.c_str());
    return false;
  }
  if (!load.ok()) {
    std::fprintf(stderr, "real_trials: %s\n", load.message.c_str());
    std::exit(1);
  }
  trial.name = to_string(which);
  std::printf(
      "\n%s: %lld samples, %lld with optical attitude; %d draws (seeds %llu..%llu)\n\n",
      trial.name.c_str(), static_cast<long long>(trial.size()),
      static_cast<long long>(trial.attitude_count()), flags.draws,
      static_cast<unsigned long long>(flags.seed),
      static_cast<unsigned long long>(flags.seed + flags.draws - 1));

  Tally truth_tally{"truth (W = S^-1, b)"};
  Tally optical_tally{"optical reference (not a peer: fitted to the optical attitude)"};
  std::vector<Tally> tallies;
  for (const Method& method : methods()) tallies.push_back(Tally{method.name});
  for (int draw = 0; draw < flags.draws; ++draw) {
    const std::uint64_t seed = flags.seed + static_cast<std::uint64_t>(draw);
    const Distortion distortion = draw_distortion(seed);
    const magcal::Samples log = distorted_samples(trial, distortion);
    const Eigen::Matrix3Xd& distorted = log.raw;
    const Calibration truth = distortion.truth(trial.mag_uT.colwise().norm().mean());
    ++truth_tally.draws;
    truth_tally.heading_deg.push_back(heading_error_deg(trial, distorted, truth));
    add_spread(trial, distorted, truth, flags.max_rate_radps, &truth_tally);
    const Calibration optical = optical_reference(trial, distorted);
    ++optical_tally.draws;
    optical_tally.heading_deg.push_back(heading_error_deg(trial, distorted, optical));
    add_spread(trial, distorted, optical, flags.max_rate_radps, &optical_tally);
    for (std::size_t m = 0; m < methods().size(); ++m) {
      Tally& tally = tallies[m];
      ++tally.draws;
      // Processor time of the process, not wall time: the machine may be shared. The
      // peers run on one thread; magcal's refinement on two, and the figure sums them.
      const std::clock_t start = std::clock();
      const PeerFit peer = methods()[m].fit(log, seed);
      tally.milliseconds +=
          1e3 * static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
      if (!peer.usable) {
        ++tally.failed;
        tally.last_message = peer.message;
        continue;
      }
      if (!peer.accepted) {
        ++tally.refused;
        tally.last_message = peer.message;
      }
      tally.heading_deg.push_back(heading_error_deg(trial, distorted, peer.calibration));
      if (std::isfinite(peer.predicted_heading_error_deg)) {
        tally.predicted_deg.push_back(peer.predicted_heading_error_deg);
      }
      add_spread(trial, distorted, peer.calibration, flags.max_rate_radps, &tally);
    }
  }
  std::printf(
      "| method | heading error added, deg RMS: mean | min | max | predicted, deg "
      "| world spread, all: 3-D / heading | gyro <= %.2g rad/s | fit CPU ms | note |\n",
      flags.max_rate_radps);
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  print_row(truth_tally);
  print_row(optical_tally);
  for (const Tally& tally : tallies) print_row(tally);
  for (const Tally& tally : tallies) {
    if (!tally.last_message.empty()) {
      std::printf("\n%s, last refusal or failure: %s\n", tally.method.c_str(),
                  tally.last_message.c_str());
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags;
  std::string error;
  if (!parse_flags(argc, argv, &flags, &error)) {
    if (error == "help") {
      usage(argv[0], "issue 12's table on the BROAD trials");
      return 0;
    }
    return usage(argv[0], error);
  }
  int present = 0;
  for (BroadTrial which : {BroadTrial::k02SlowRotation, BroadTrial::k21FastCombined}) {
    present += run_trial(which, flags) ? 1 : 0;
  }
  if (present == 0) {
    std::printf("no BROAD trial found: nothing to measure (exit 0)\n");
  }
  return 0;
}
