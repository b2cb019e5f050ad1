// magcal_log end to end: magcal_sim --pty is the device, on a real pseudo-terminal
// (openpty), and both run as separate processes, as a user runs them.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "logger.h"
#include "magcal/json.h"
#include "magcal/read.h"
#include "magcal/simulate.h"
#include "support/pty_harness.h"

namespace magcal {
namespace {

using testing::Child;
using testing::ExpectSameSamples;
using testing::ScratchDir;

// The apps' exit codes (docs/exit_codes.md), as magcal_log uses them.
constexpr int kExitOk = 0;
constexpr int kExitPortError = 1;  // the input (the port) cannot be used
constexpr int kExitFitRefused = 2;
constexpr int kExitUsage = 3;
constexpr int kExitHangUp = 4;
constexpr int kExitOutputError = 5;

class LogSession {
 public:
  // Starts the simulated device; returns false (with a test failure) if it does not
  // print its pty.
  bool start_device(std::vector<std::string> args) {
    args.insert(args.begin(), {MAGCAL_SIM_BIN, "--pty", "--record", dir / "sent.csv"});
    device_ = std::make_unique<Child>(args, dir / "sim.out", dir / "sim.err",
                                      /*stdout_pipe=*/true);
    pty_ = device_->read_line();
    EXPECT_EQ(pty_.rfind("/dev/", 0), 0u)
        << "no pty path; stderr: " << device_->stderr_text();
    return !pty_.empty();
  }

  std::unique_ptr<Child> start_logger(std::vector<std::string> args,
                                      const std::string& name = "log") {
    std::vector<std::string> argv = {MAGCAL_LOG_BIN, "-p", pty_, "--summary-json",
                                     dir / (name + ".json")};
    argv.insert(argv.end(), args.begin(), args.end());
    return std::make_unique<Child>(argv, dir / (name + ".out"), dir / (name + ".err"));
  }

  // Runs the logger to its end; returns its exit code.
  int run_logger(std::vector<std::string> args) {
    logger_ = start_logger(std::move(args));
    return logger_->wait();
  }

  nlohmann::json summary(const std::string& name = "log") const {
    const std::string text = testing::read_file(dir / (name + ".json"));
    return nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  }

  std::vector<testing::SampleRow> logged() const {
    return testing::read_logger_csv(dir / "out.csv");
  }
  // Only complete once the device has exited (it flushes the record at the end).
  std::vector<testing::SampleRow> sent() const {
    return testing::read_record(dir / "sent.csv");
  }

  int wait_device() { return device_->wait(); }
  Child& device() { return *device_; }
  Child& logger() { return *logger_; }
  const std::string& pty() const { return pty_; }
  std::string logger_stderr() const { return logger_->stderr_text(); }

  ScratchDir dir;

 private:
  std::unique_ptr<Child> device_;
  std::unique_ptr<Child> logger_;
  std::string pty_;
};

std::int64_t Bad(const nlohmann::json& summary, const char* reason) {
  return summary["bad"][reason].get<std::int64_t>();
}

// ---- Pieces of the reading side -----------------------------------------------------

TEST(LineSplitter, SameLinesHoweverTheBytesArrive) {
  const std::string stream =
      "1,2,3\r\n$MAG,1,1,2,3*4A\n\n# hello\r\n" + std::string(300, 'x') + "\nlast,";
  std::vector<std::pair<std::string, bool>> whole;
  logger::LineSplitter splitter;
  splitter.feed(stream.data(), stream.size(), [&](std::string_view line, bool too_long) {
    whole.emplace_back(std::string(line), too_long);
  });
  ASSERT_EQ(whole.size(), 5u);
  EXPECT_EQ(whole[0].first, "1,2,3\r");
  EXPECT_EQ(whole[2].first, "");
  EXPECT_TRUE(whole[4].second);
  EXPECT_EQ(whole[4].first.size(), size_t{MAGCAL_PROTOCOL_MAX_LINE} + 1);
  EXPECT_EQ(splitter.pending(), "last,");
  EXPECT_EQ(splitter.pending_bytes(), 5u);

  // Byte by byte.
  std::vector<std::pair<std::string, bool>> bytewise;
  logger::LineSplitter one;
  for (const char c : stream) {
    one.feed(&c, 1, [&](std::string_view line, bool too_long) {
      bytewise.emplace_back(std::string(line), too_long);
    });
  }
  EXPECT_EQ(bytewise, whole);
}

TEST(LineSplitter, LengthLimitAllowsACarriageReturn) {
  const std::string longest(MAGCAL_PROTOCOL_MAX_LINE, '1');
  std::vector<bool> too_long;
  logger::LineSplitter splitter;
  const std::string stream = longest + "\r\n" + longest + "1\r\n" + longest + "11\n";
  splitter.feed(stream.data(), stream.size(),
                [&](std::string_view, bool flag) { too_long.push_back(flag); });
  // 120 + '\r' is kept whole; 121 + '\r' and 122 exceed the 121 bytes (the limit and a
  // '\r') the splitter keeps, whatever the last byte.
  EXPECT_EQ(too_long, (std::vector<bool>{false, true, true}));
}

TEST(SequenceTracker, CountsGapsAcrossTheWrapAndRestartsApart) {
  logger::SequenceTracker tracker;
  EXPECT_EQ(tracker.observe(4294967294u), 0u);
  EXPECT_EQ(tracker.observe(4294967295u), 0u);
  EXPECT_EQ(tracker.observe(0u), 0u);  // wrap: consecutive
  EXPECT_EQ(tracker.observe(3u), 2u);  // 1 and 2 missing
  EXPECT_EQ(tracker.observe(3u), 0u);  // repeated: a restart, not a loss
  EXPECT_EQ(tracker.observe(0u), 0u);  // backwards: a restart
  EXPECT_EQ(tracker.observe(1u), 0u);
  EXPECT_EQ(tracker.missing(), 2);
  EXPECT_EQ(tracker.gaps(), 1);
  EXPECT_EQ(tracker.restarts(), 2);
}

// ---- End to end ---------------------------------------------------------------------

// Every fault kind once (drop twice), then a hang-up in the middle of a line: the CSV
// holds exactly the samples sent intact, and each fault is counted under its reason.
TEST(MagcalLog, CountsEveryFaultAndKeepsExactlyTheSamplesSent) {
  LogSession session;
  ASSERT_TRUE(session.start_device(
      {"--rate",      "2000",        "--fault",       "garbage@100", "--fault",
       "long@200",    "--fault",     "checksum@300",  "--fault",     "drop@400:2",
       "--fault",     "partial@500", "--fault",       "value@600",   "--fault",
       "message@700", "--fault",     "garbage@800:3", "--fault",     "hangup@1000"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--verbose"}), kExitHangUp)
      << session.logger_stderr();
  EXPECT_EQ(session.wait_device(), 0) << session.device().stderr_text();

  const std::vector<testing::SampleRow> sent = session.sent();
  // 1000 samples, of which checksum, 2 drops, partial and value consumed five.
  EXPECT_EQ(sent.size(), 995u);
  ExpectSameSamples(session.logged(), sent, /*compare_seq=*/true);

  const nlohmann::json summary = session.summary();
  ASSERT_FALSE(summary.is_discarded());
  EXPECT_EQ(summary["samples"], 995);
  EXPECT_EQ(Bad(summary, "garbage"), 4);
  EXPECT_EQ(Bad(summary, "too long"), 1);
  EXPECT_EQ(Bad(summary, "bad checksum"), 1);
  EXPECT_EQ(Bad(summary, "bad value"), 1);
  EXPECT_EQ(Bad(summary, "partial"), 2);  // the injected one and the hang-up's
  EXPECT_EQ(summary["messages"], 1);
  EXPECT_EQ(summary["seq_missing"], 5);  // checksum, drop x 2, partial, value
  EXPECT_EQ(summary["seq_gaps"], 4);
  EXPECT_EQ(summary["seq_restarts"], 0);
  EXPECT_EQ(summary["stop"], "device hung up");

  // --verbose named each bad line with its reason and line number.
  const std::string log = session.logger_stderr();
  EXPECT_NE(log.find("line 101: garbage"), std::string::npos) << log;
  EXPECT_NE(log.find(": too long: "), std::string::npos) << log;
  EXPECT_NE(log.find(": bad checksum: \"$MAG,300,"), std::string::npos) << log;
  EXPECT_NE(log.find("2 sample(s) missing before seq 402"), std::string::npos) << log;
  EXPECT_NE(log.find("device: # magcal_sim: message 1"), std::string::npos) << log;

  // magcal_fit's reader takes the CSV with default options: every row, nothing skipped.
  Samples samples;
  const ReadReport report =
      read_samples(session.dir / "out.csv", ReadOptions(), &samples);
  ASSERT_TRUE(report.ok()) << report.message;
  EXPECT_EQ(samples.size(), 995);
  EXPECT_EQ(report.lines_skipped, 0) << report.BriefReport();
  ASSERT_EQ(samples.time_s.size(), 995u);
}

TEST(MagcalLog, PlainProtocolRoundTripsAndItsFaultsAreCounted) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--protocol", "plain", "--rate", "2000", "--samples",
                                    "600", "--fault", "garbage@50", "--fault", "long@60",
                                    "--fault", "partial@70", "--fault", "value@80"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv"}), kExitHangUp)
      << session.logger_stderr();
  EXPECT_EQ(session.wait_device(), 0);
  const std::vector<testing::SampleRow> sent = session.sent();
  EXPECT_EQ(sent.size(), 598u);
  ExpectSameSamples(session.logged(), sent, /*compare_seq=*/false);
  const nlohmann::json summary = session.summary();
  EXPECT_EQ(Bad(summary, "garbage"), 1);
  EXPECT_EQ(Bad(summary, "too long"), 1);
  EXPECT_EQ(Bad(summary, "partial"), 1);  // the clean hang-up at the end cuts no line
  EXPECT_EQ(Bad(summary, "bad value"), 1);
  EXPECT_EQ(summary["seq_missing"], 0);  // plain lines cannot tell
  // No seq column for plain lines.
  const std::string csv = testing::read_file(session.dir / "out.csv");
  EXPECT_NE(csv.find("\nt_s,mag_x,mag_y,mag_z\n"), std::string::npos);
}

TEST(MagcalLog, HangUpMidLineLosesNothingBeforeIt) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "1000", "--fault", "hangup@300"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv"}), kExitHangUp);
  EXPECT_EQ(session.wait_device(), 0);
  const std::vector<testing::SampleRow> sent = session.sent();
  ASSERT_EQ(sent.size(), 300u);
  ExpectSameSamples(session.logged(), sent, /*compare_seq=*/true);
  const nlohmann::json summary = session.summary();
  EXPECT_EQ(Bad(summary, "partial"), 1);
  EXPECT_EQ(summary["bad_total"], 1);
  EXPECT_EQ(summary["seq_missing"], 0);
}

TEST(MagcalLog, SequenceWrapIsNoLoss) {
  LogSession session;
  ASSERT_TRUE(session.start_device(
      {"--rate", "1000", "--samples", "20", "--seq-start", "4294967290"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv"}), kExitHangUp);
  EXPECT_EQ(session.wait_device(), 0);
  ExpectSameSamples(session.logged(), session.sent(), /*compare_seq=*/true);
  EXPECT_EQ(session.logged().back().seq, "13");
  EXPECT_EQ(session.summary()["seq_missing"], 0);
  EXPECT_EQ(session.summary()["seq_restarts"], 0);
}

TEST(MagcalLog, StopsAfterSamplesN) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "1000"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--samples", "150"}),
            kExitOk)
      << session.logger_stderr();
  session.device().signal(SIGTERM);
  EXPECT_EQ(session.wait_device(), 0);
  const std::vector<testing::SampleRow> logged = session.logged();
  EXPECT_EQ(logged.size(), 150u);
  ExpectSameSamples(logged, session.sent(), /*compare_seq=*/true, /*prefix=*/true);
  EXPECT_EQ(session.summary()["stop"], "--samples reached");
}

TEST(MagcalLog, StopsAfterDuration) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "500"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--duration", "0.5"}),
            kExitOk);
  session.device().signal(SIGTERM);
  EXPECT_EQ(session.wait_device(), 0);
  const nlohmann::json summary = session.summary();
  EXPECT_EQ(summary["stop"], "--duration elapsed");
  EXPECT_GE(summary["elapsed_s"].get<double>(), 0.5);
  const std::vector<testing::SampleRow> logged = session.logged();
  EXPECT_EQ(static_cast<std::int64_t>(logged.size()),
            summary["samples"].get<std::int64_t>());
  EXPECT_GT(logged.size(), 0u);
  ExpectSameSamples(logged, session.sent(), /*compare_seq=*/true, /*prefix=*/true);
}

// A signal in the middle of a fast stream: every complete line the logger read is in the
// file (lines == samples, no holes: the CSV is an exact prefix of what was sent).
class MagcalLogSignal : public ::testing::TestWithParam<int> {};

TEST_P(MagcalLogSignal, LosesNothing) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "2000"}));
  std::unique_ptr<Child> logger = session.start_logger({"-o", session.dir / "out.csv"});
  // Rows reach the file within the 0.5 s flush period.
  ASSERT_TRUE(testing::wait_for_rows(session.dir / "out.csv", 500))
      << logger->stderr_text();
  logger->signal(GetParam());
  EXPECT_EQ(logger->wait(), kExitOk) << logger->stderr_text();
  session.device().signal(SIGTERM);
  EXPECT_EQ(session.wait_device(), 0);
  const nlohmann::json summary = session.summary();
  const std::vector<testing::SampleRow> logged = session.logged();
  EXPECT_GE(logged.size(), 500u);
  EXPECT_EQ(static_cast<std::int64_t>(logged.size()),
            summary["samples"].get<std::int64_t>());
  EXPECT_EQ(summary["lines"], summary["samples"]);
  EXPECT_EQ(summary["bad_total"], 0);
  EXPECT_EQ(summary["seq_missing"], 0);
  EXPECT_EQ(summary["stop"], "interrupted");
  ExpectSameSamples(logged, session.sent(), /*compare_seq=*/true, /*prefix=*/true);
}

INSTANTIATE_TEST_SUITE_P(IntAndTerm, MagcalLogSignal, ::testing::Values(SIGINT, SIGTERM),
                         [](const ::testing::TestParamInfo<int>& info) {
                           return info.param == SIGINT ? std::string("SIGINT")
                                                       : std::string("SIGTERM");
                         });

TEST(MagcalLog, NeverOverwritesWithoutForce) {
  LogSession session;
  const std::string out = session.dir / "out.csv";
  { std::ofstream(out) << "precious\n"; }
  ASSERT_TRUE(session.start_device({"--rate", "1000", "--samples", "50"}));
  EXPECT_EQ(session.run_logger({"-o", out}), kExitOutputError);
  EXPECT_NE(session.logger_stderr().find("exists; use --force"), std::string::npos)
      << session.logger_stderr();
  EXPECT_EQ(testing::read_file(out), "precious\n");

  // The device is still waiting for a reader that stays: --force replaces the file.
  EXPECT_EQ(session.run_logger({"-o", out, "--force"}), kExitHangUp)
      << session.logger_stderr();
  EXPECT_EQ(session.wait_device(), 0);
  ExpectSameSamples(session.logged(), session.sent(), /*compare_seq=*/true);
}

TEST(MagcalLog, ClearErrorsForPortProblems) {
  ScratchDir dir;
  auto run = [&](std::vector<std::string> args, std::string* err) {
    args.insert(args.begin(), MAGCAL_LOG_BIN);
    Child child(args, dir / "out.txt", dir / "err.txt");
    const int code = child.wait();
    *err = child.stderr_text();
    return code;
  };
  std::string err;
  EXPECT_EQ(run({"-p", "/dev/does-not-exist", "-o", dir / "a.csv"}, &err),
            kExitPortError);
  EXPECT_NE(err.find("no such port"), std::string::npos) << err;

  { std::ofstream(dir / "file") << "x"; }
  EXPECT_EQ(run({"-p", dir / "file", "-o", dir / "b.csv"}, &err), kExitPortError);
  EXPECT_NE(err.find("not a serial port"), std::string::npos) << err;

  EXPECT_EQ(run({"-p", dir / "file", "-b", "12345", "-o", dir / "c.csv"}, &err),
            kExitUsage);
  EXPECT_NE(err.find("baud rate 12345 is not supported"), std::string::npos) << err;

  // The CSV is created only once the port is open.
  struct stat info {};
  EXPECT_NE(stat((dir / "a.csv").c_str(), &info), 0);
}

TEST(MagcalLog, PermissionDeniedIsNamed) {
  if (geteuid() == 0) {
    GTEST_SKIP() << "running as root: permissions do not apply, so EACCES cannot happen";
  }
  ScratchDir dir;
  { std::ofstream(dir / "locked") << "x"; }
  chmod((dir / "locked").c_str(), 0);
  Child child({MAGCAL_LOG_BIN, "-p", dir / "locked", "-o", dir / "a.csv"},
              dir / "out.txt", dir / "err.txt");
  EXPECT_EQ(child.wait(), kExitPortError);
  EXPECT_NE(child.stderr_text().find("permission denied"), std::string::npos)
      << child.stderr_text();
}

TEST(MagcalLog, SecondLoggerOnTheSamePortIsRefused) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "500"}));
  std::unique_ptr<Child> first =
      session.start_logger({"-o", session.dir / "out.csv"}, "first");
  ASSERT_TRUE(testing::wait_for_rows(session.dir / "out.csv", 1)) << first->stderr_text();
  std::unique_ptr<Child> second =
      session.start_logger({"-o", session.dir / "second.csv"}, "second");
  EXPECT_EQ(second->wait(), kExitPortError);
  EXPECT_NE(second->stderr_text().find("in use"), std::string::npos)
      << second->stderr_text();
  first->signal(SIGINT);
  EXPECT_EQ(first->wait(), kExitOk);
  session.device().signal(SIGTERM);
  EXPECT_EQ(session.wait_device(), 0);
  // The refused logger disturbed nothing.
  const nlohmann::json summary = session.summary("first");
  EXPECT_EQ(summary["bad_total"], 0);
  EXPECT_EQ(summary["seq_missing"], 0);
  ExpectSameSamples(session.logged(), session.sent(), /*compare_seq=*/true,
                    /*prefix=*/true);
}

TEST(MagcalLog, LiveStatusLineOnATerminal) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "500"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--duration", "1.2",
                                "--status", "tty", "--units", "uT"}),
            kExitOk);
  session.device().signal(SIGTERM);
  session.wait_device();
  const std::string err = session.logger_stderr();
  // Redrawn in place a few times a second: back to the area's first line (carriage
  // return, cursor up), erase to the end of the screen, the lines.
  std::size_t redraws = 0;
  for (std::size_t at = err.find("\033[J"); at != std::string::npos;
       at = err.find("\033[J", at + 1)) {
    ++redraws;
  }
  EXPECT_GE(redraws, 3u) << err;
  EXPECT_NE(err.find("\r\033[A"), std::string::npos) << err;
  EXPECT_NE(err.find("elapsed 0:0"), std::string::npos) << err;
  EXPECT_NE(err.find(" samples  "), std::string::npos) << err;
  EXPECT_NE(err.find(" Hz  lost 0  bad 0\ncoverage ["), std::string::npos) << err;
  EXPECT_NE(err.find(" % of 90 %"), std::string::npos) << err;
  EXPECT_NE(testing::read_file(session.dir / "out.csv")
                .find("t_s,mag_x_uT,mag_y_uT,mag_z_uT,seq"),
            std::string::npos);
}

// --status plain, for logs: one line of its own every 5 s, no escapes, nothing redrawn.
TEST(MagcalLog, PlainStatusIsOneLinePerInterval) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "200"}));
  EXPECT_EQ(session.run_logger(
                {"-o", session.dir / "out.csv", "--duration", "6", "--status", "plain"}),
            kExitOk);
  session.device().signal(SIGTERM);
  session.wait_device();
  const std::string err = session.logger_stderr();
  EXPECT_EQ(err.find('\033'), std::string::npos) << err;
  EXPECT_EQ(err.find('\r'), std::string::npos) << err;
  std::size_t status_lines = 0;
  std::istringstream lines(err);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("magcal_log: 5 s: ", 0) == 0 &&
        line.find(" samples  ") != std::string::npos &&
        line.find("coverage ") != std::string::npos) {
      ++status_lines;
    }
  }
  EXPECT_EQ(status_lines, 1u) << err;
}

// The coverage shown never goes back while the samples are all kept: every redraw's
// figure is at least the one before, whatever the live fit does to the centre. (The
// figure-eight at 100 Hz is the case seen: each new centre moved directions to other
// cells, and the figure recomputed each time went 15, 21, 16, 18, 22, 19 %: six steps
// back in 31 redraws.)
TEST(MagcalLog, CoverageShownNeverGoesBack) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "100", "--trajectory", "figure-eight"}));
  EXPECT_EQ(session.run_logger(
                {"-o", session.dir / "out.csv", "--duration", "8", "--status", "tty"}),
            kExitOk);
  session.device().signal(SIGTERM);
  session.wait_device();
  const std::string err = session.logger_stderr();
  std::vector<int> shown;
  for (std::size_t at = err.find("] "); at != std::string::npos;
       at = err.find("] ", at + 1)) {
    int percent = -1;
    if (std::sscanf(err.c_str() + at, "] %d %% of", &percent) == 1) {
      shown.push_back(percent);
    }
  }
  ASSERT_GE(shown.size(), 10u) << err;
  for (std::size_t i = 1; i < shown.size(); ++i) {
    EXPECT_GE(shown[i], shown[i - 1]) << "redraw " << i;
  }
  EXPECT_GT(shown.back(), 10) << "8 s of a figure-eight";
}

TEST(MagcalLog, UntilCoverageStops) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "1000", "--trajectory", "tumble"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--until-coverage", "60"}),
            kExitOk)
      << session.logger_stderr();
  session.device().signal(SIGTERM);
  session.wait_device();
  const nlohmann::json summary = session.summary();
  EXPECT_EQ(summary["stop"], "--until-coverage reached");
  EXPECT_GE(summary["coverage_percent"].get<double>(), 60.0);
}

// --fit writes cal.json next to the CSV, and it recovers the simulated truth.
TEST(MagcalLog, FitWritesCalibrationNextToTheCsv) {
  LogSession session;
  constexpr int kSamples = 3000;
  ASSERT_TRUE(
      session.start_device({"--rate", "3000", "--samples", std::to_string(kSamples),
                            "--trajectory", "tumble", "--stay-open"}));
  // --field takes magcal_fit's syntax, units included.
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--samples",
                                std::to_string(kSamples), "--fit", "--units", "uT",
                                "--field", "48.5uT"}),
            kExitOk)
      << session.logger_stderr();
  session.device().signal(SIGTERM);
  session.wait_device();
  Calibration calibration;
  std::string error;
  ASSERT_TRUE(load_calibration(session.dir / "cal.json", &calibration, &error)) << error;
  // Offset: per-axis sigma of a sphere centre from N uniform directions is about
  // sigma_noise * sqrt(3 / N); the noise here is 0.3 uT white, 0.15 uT quantisation
  // (0.043 uT) and 0.01 uT rounding, about 0.31 uT in all: 0.31 * sqrt(3 / 3000) = 0.0098
  // uT. 10 sigma = 0.1 uT leaves room for the ellipsoid's anisotropy.
  const Calibration truth = thesis_truth();
  EXPECT_LT((calibration.offset - truth.offset).cwiseAbs().maxCoeff(), 0.1)
      << calibration.offset.transpose() << " vs " << truth.offset.transpose();
  EXPECT_EQ(session.summary()["fit"]["status"], "ok");
  EXPECT_EQ(calibration.field_strength, 48.5);
  EXPECT_EQ(calibration.raw_units, "uT");
  EXPECT_EQ(calibration.field_units, "uT");
}

// --device-fit: the simulated device runs the firmware's own calibration (magcal_sim
// links it); magcal_log starts and ends the run, reads the stored calibration back and
// compares it with its own fit of the same samples.
TEST(MagcalLog, DeviceFitMatchesTheHostFitOfTheSameSamples) {
  LogSession session;
  constexpr int kSamples = 3000;
  ASSERT_TRUE(session.start_device({"--rate", "2000", "--trajectory", "tumble",
                                    "--samples", "100000", "--stay-open"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--samples",
                                std::to_string(kSamples), "--device-fit"}),
            kExitOk)
      << session.logger_stderr();
  session.device().signal(SIGTERM);
  session.wait_device();
  const nlohmann::json device = session.summary()["device_fit"];
  ASSERT_TRUE(device.is_object()) << session.summary().dump(2);
  EXPECT_EQ(device["answered"], true);
  EXPECT_EQ(device["status"], "ok");
  EXPECT_EQ(device["stored"], true);
  EXPECT_EQ(device["host_status"], "ok");
  // The host fits exactly the samples the device fitted: those from its "run started"
  // on, as many as its result counts (it was ahead by the lines in flight at the stop).
  EXPECT_EQ(device["host_samples"], device["samples"]);
  EXPECT_GT(device["host_samples"].get<int>(), kSamples / 2);
  // Both fit the same samples: they differ by much less than either errs
  // (tests/firmware/magfit_test.cc finds the two errors within a few percent of each
  // other; the lines round b to 0.001 uT and W to 1e-6).
  EXPECT_LT(device["heading_difference_deg"].get<double>(),
            0.5 * device["host_predicted_heading_error_deg"].get<double>());
  const std::string err = session.logger_stderr();
  EXPECT_NE(err.find("device calibration stored in its flash and applied"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("heading difference from magcal_log's fit of the same"),
            std::string::npos)
      << err;
  // The CSV keeps the device's lines as comments and only samples logged before the
  // stop.
  EXPECT_EQ(session.logged().size(), static_cast<std::size_t>(kSamples));
  const std::string csv = testing::read_file(session.dir / "out.csv");
  EXPECT_NE(csv.find("# device: $CALR,stored,ok,"), std::string::npos);
}

TEST(MagcalLog, DeviceFitRefusedIsExitTwo) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "2000", "--trajectory", "yaw-only",
                                    "--samples", "100000", "--stay-open"}));
  EXPECT_EQ(session.run_logger(
                {"-o", session.dir / "out.csv", "--samples", "2000", "--device-fit"}),
            kExitFitRefused)
      << session.logger_stderr();
  session.device().signal(SIGTERM);
  session.wait_device();
  const nlohmann::json device = session.summary()["device_fit"];
  EXPECT_EQ(device["status"], "ill-conditioned") << device.dump(2);
  EXPECT_NE(session.logger_stderr().find("the device refused its calibration"),
            std::string::npos)
      << session.logger_stderr();
}

// Runs magcal_log with args (no device needed: these fail before the port is opened).
int RunLogger(const ScratchDir& dir, std::vector<std::string> args, std::string* err) {
  args.insert(args.begin(), MAGCAL_LOG_BIN);
  Child child(args, dir / "out.txt", dir / "err.txt");
  const int code = child.wait();
  *err = child.stderr_text();
  return code;
}

// With --force the fit (or the summary) written at the end would replace the recording:
// refused at startup, before the port is opened (the port here does not exist, so
// getting past this check would exit 1).
TEST(MagcalLog, RefusesToWriteTheFitOrSummaryOverTheCsv) {
  ScratchDir dir;
  { std::ofstream(dir / "cal.json") << "precious\n"; }
  { std::ofstream(dir / "out.csv") << "precious\n"; }
  symlink((dir / "out.csv").c_str(), (dir / "link.json").c_str());
  const std::string port = "/dev/does-not-exist";
  const std::vector<std::vector<std::string>> cases = {
      {"-o", dir / "cal.json", "--fit", "--force"},
      {"-o", dir / "out.csv", "--fit", "--fit-output", dir / "out.csv", "--force"},
      {"-o", dir / "out.csv", "--fit", "--fit-output", dir.path() + "/./out.csv"},
      {"-o", dir / "out.csv", "--fit", "--fit-output", dir / "link.json", "--force"},
      {"-o", dir / "out.csv", "--summary-json", dir / "out.csv", "--force"},
      {"-o", dir / "new.csv", "--fit", "--summary-json", dir / "cal.json"},
  };
  for (const std::vector<std::string>& flags : cases) {
    std::vector<std::string> args = {"-p", port};
    args.insert(args.end(), flags.begin(), flags.end());
    std::string err;
    std::string command;
    for (const std::string& arg : flags) command += arg + " ";
    SCOPED_TRACE(command);
    EXPECT_EQ(RunLogger(dir, args, &err), kExitUsage);
    EXPECT_EQ(err.rfind("magcal_log: ", 0), 0u) << err;
    EXPECT_TRUE(err.find("is the CSV") != std::string::npos ||
                err.find("is the fit output") != std::string::npos)
        << err;
  }
  EXPECT_EQ(testing::read_file(dir / "cal.json"), "precious\n");
  EXPECT_EQ(testing::read_file(dir / "out.csv"), "precious\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "new.csv"));
}

// An existing cal.json without --force is refused before the session, as the CSV is,
// rather than after it with the fit thrown away.
TEST(MagcalLog, ExistingFitOutputIsRefusedAtTheStart) {
  LogSession session;
  { std::ofstream(session.dir / "cal.json") << "precious\n"; }
  ASSERT_TRUE(session.start_device({"--rate", "1000", "--samples", "50"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--fit"}),
            kExitOutputError);
  const std::string err = session.logger_stderr();
  EXPECT_NE(err.find("magcal_log: " + session.dir / "cal.json" +
                     " exists; use --force to overwrite it"),
            std::string::npos)
      << err;
  EXPECT_EQ(err.find("logging"), std::string::npos) << "the session started: " << err;
  EXPECT_FALSE(std::filesystem::exists(session.dir / "out.csv"));
  EXPECT_EQ(testing::read_file(session.dir / "cal.json"), "precious\n");
  session.device().signal(SIGTERM);
  session.wait_device();
}

// A hang-up after too few samples for a fit: the refused fit (2) is what a script that
// asked for --fit needs to see; the hang-up (4) would hide it.
TEST(MagcalLog, RefusedFitOutranksAHangUp) {
  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "1000", "--samples", "30"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--fit"}), kExitFitRefused)
      << session.logger_stderr();
  EXPECT_EQ(session.wait_device(), 0);
  const nlohmann::json summary = session.summary();
  EXPECT_EQ(summary["stop"], "device hung up") << summary.dump();
  EXPECT_NE(summary["fit"]["status"], "ok");
  EXPECT_EQ(summary["exit_code"], kExitFitRefused);
  EXPECT_FALSE(std::filesystem::exists(session.dir / "cal.json"));
  // The CSV is still complete.
  ExpectSameSamples(session.logged(), session.sent(), /*compare_seq=*/true);
}

// Bad flag values: one line naming the flag and what it takes, with the app's prefix
// (not CLI11's "Value 0 not in range 0.000000 to 1797693...").
TEST(MagcalLog, BadFlagValuesNameTheFlag) {
  ScratchDir dir;
  const std::vector<std::vector<std::string>> cases = {
      {"--samples", "0"},        {"--samples", "-3"},
      {"--duration", "-1"},      {"--duration", "0"},
      {"--duration", "nan"},     {"--field", "abc"},
      {"--field", "0"},          {"--field", "-48.5uT"},
      {"--until-coverage", "0"}, {"--until-coverage", "101"},
      {"--web", "65536"},        {"--web", "-2"},
  };
  for (const std::vector<std::string>& flag : cases) {
    SCOPED_TRACE(flag[0] + " " + flag[1]);
    std::vector<std::string> args = {"-p", "/dev/does-not-exist", "-o", dir / "a.csv"};
    args.insert(args.end(), flag.begin(), flag.end());
    std::string err;
    EXPECT_EQ(RunLogger(dir, args, &err), kExitUsage);
    EXPECT_EQ(err.rfind("magcal_log: " + flag[0] + ": expected ", 0), 0u) << err;
    EXPECT_NE(err.find(flag[1]), std::string::npos) << err;
    EXPECT_EQ(err.find("1797693"), std::string::npos) << err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "a.csv"));
}

// --web's flags: --web-bind takes an IP address (a name would be looked up, and the Host
// check compares addresses) and needs --web; --fit-output needs --fit or --web.
TEST(MagcalLog, WebFlagsAreChecked) {
  ScratchDir dir;
  const std::vector<std::string> base = {"-p", "/dev/does-not-exist", "-o",
                                         dir / "a.csv"};
  const auto run = [&](std::vector<std::string> extra, std::string* err) {
    std::vector<std::string> args = base;
    args.insert(args.end(), extra.begin(), extra.end());
    return RunLogger(dir, args, err);
  };
  std::string err;
  EXPECT_EQ(run({"--web", "0", "--web-bind", "evil.example"}, &err), kExitUsage);
  EXPECT_EQ(err.rfind("magcal_log: --web-bind: expected an IP address", 0), 0u) << err;
  EXPECT_EQ(run({"--web-bind", "127.0.0.1"}, &err), kExitUsage);
  EXPECT_EQ(err.rfind("magcal_log: --web-bind needs --web", 0), 0u) << err;
  EXPECT_EQ(run({"--fit-output", dir / "c.json"}, &err), kExitUsage);
  EXPECT_EQ(err.rfind("magcal_log: --fit-output needs --fit or --web", 0), 0u) << err;
  // With --web alone, --fit-output is where the page saves: past the flags, the port.
  EXPECT_EQ(run({"--web", "0", "--fit-output", dir / "c.json"}, &err), kExitPortError)
      << err;
  EXPECT_FALSE(std::filesystem::exists(dir / "a.csv"));
}

// A port already taken: exit 5 before the session starts, no CSV made.
TEST(MagcalLog, WebPortTakenIsAnOutputErrorBeforeTheCsv) {
  const int taken = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(taken, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0);
  ASSERT_EQ(listen(taken, 1), 0);
  socklen_t length = sizeof address;
  getsockname(taken, reinterpret_cast<sockaddr*>(&address), &length);
  const std::string port = std::to_string(ntohs(address.sin_port));

  LogSession session;
  ASSERT_TRUE(session.start_device({"--rate", "100"}));
  EXPECT_EQ(session.run_logger({"-o", session.dir / "out.csv", "--web", port}),
            kExitOutputError);
  EXPECT_NE(session.logger_stderr().find("cannot listen on 127.0.0.1:" + port),
            std::string::npos)
      << session.logger_stderr();
  EXPECT_FALSE(std::filesystem::exists(session.dir / "out.csv"));
  close(taken);
}

}  // namespace
}  // namespace magcal
