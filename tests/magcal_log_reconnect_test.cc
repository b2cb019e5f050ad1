// magcal_log --reconnect: the device (magcal_sim --pty) goes away mid-session and a new
// one appears behind the same link path, as /dev/serial/by-id/... does when a USB cable
// is pulled and plugged back. Both run as separate processes, as a user runs them.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/pty_harness.h"

namespace magcal {
namespace {

using testing::Child;
using testing::ExpectSameSamples;
using testing::SampleRow;
using testing::ScratchDir;

// A simulated device: its pty path, its process, the record of what it sent.
struct Device {
  std::unique_ptr<Child> process;
  std::string pty;
  std::string record;
};

Device StartDevice(const ScratchDir& dir, const std::string& name,
                   std::vector<std::string> args) {
  Device device;
  device.record = dir / (name + ".csv");
  args.insert(args.begin(), {MAGCAL_SIM_BIN, "--pty", "--record", device.record});
  device.process = std::make_unique<Child>(args, dir / (name + ".out"),
                                           dir / (name + ".err"), /*stdout_pipe=*/true);
  device.pty = device.process->read_line();
  EXPECT_EQ(device.pty.rfind("/dev/", 0), 0u) << device.process->stderr_text();
  return device;
}

// Points `link` at `target`, replacing it in one step (rename), as udev does.
void PointLink(const std::string& link, const std::string& target) {
  const std::string temporary = link + ".new";
  unlink(temporary.c_str());
  ASSERT_EQ(symlink(target.c_str(), temporary.c_str()), 0);
  ASSERT_EQ(rename(temporary.c_str(), link.c_str()), 0);
}

// Waits until `child`'s stderr holds `text`; false after the harness's deadline.
bool WaitForStderr(const Child& child, const std::string& text) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(testing::kTimeoutS);
  while (std::chrono::steady_clock::now() < deadline) {
    if (child.stderr_text().find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

// The CSV's comment lines that mark a gap.
std::vector<std::string> GapComments(const std::string& csv) {
  std::vector<std::string> lines;
  std::istringstream in(csv);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# reconnect: ", 0) == 0) lines.push_back(line);
  }
  return lines;
}

// The logger on the link, with --reconnect; the link is removed once the port is open
// (as udev removes a by-id link when the cable is pulled), so that nothing but the new
// device can be opened through it.
std::unique_ptr<Child> StartLogger(const ScratchDir& dir, const std::string& link,
                                   std::vector<std::string> args) {
  std::vector<std::string> argv = {MAGCAL_LOG_BIN,
                                   "-p",
                                   link,
                                   "-o",
                                   dir / "out.csv",
                                   "--reconnect",
                                   "--status",
                                   "none",
                                   "--summary-json",
                                   dir / "log.json"};
  argv.insert(argv.end(), args.begin(), args.end());
  auto logger = std::make_unique<Child>(argv, dir / "log.out", dir / "log.err");
  EXPECT_TRUE(WaitForStderr(*logger, "logging " + link)) << logger->stderr_text();
  unlink(link.c_str());
  return logger;
}

// A session on a link whose first device (`samples` samples at 500 Hz) hung up: the
// logger (--reconnect, `logger_args`) waits for the port to come back.
class MagcalLogReconnect : public ::testing::Test {
 protected:
  void Unplug(int samples, std::vector<std::string> logger_args) {
    first_ = StartDevice(dir_, "sent1", {"--rate", "500", "-n", std::to_string(samples)});
    PointLink(link_, first_.pty);
    logger_ = StartLogger(dir_, link_, std::move(logger_args));
    EXPECT_EQ(first_.process->wait(), 0);
    ASSERT_TRUE(WaitForStderr(*logger_, "waiting for the port to come back"))
        << logger_->stderr_text();
  }
  // A second device (`samples` at 500 Hz, `args`) appears behind the link.
  Device PlugIn(int samples, std::vector<std::string> args) {
    args.insert(args.begin(), {"--rate", "500", "-n", std::to_string(samples)});
    Device device = StartDevice(dir_, "sent2", args);
    PointLink(link_, device.pty);
    return device;
  }
  std::string Csv() const { return testing::read_file(dir_ / "out.csv"); }
  nlohmann::json Summary() const {
    return nlohmann::json::parse(testing::read_file(dir_ / "log.json"));
  }

  ScratchDir dir_;
  std::string link_ = dir_ / "usb-magcal-if00";
  Device first_;
  std::unique_ptr<Child> logger_;
};

// The first device sends 300 samples (seq 0 to 299) and hangs up; 50 samples later
// (seq 350) the second appears behind the same link. Every sample of both is in the CSV
// once, in order, and one comment line before seq 350 says when and how many were lost.
TEST_F(MagcalLogReconnect, AppendsToTheSameCsvAfterTheDeviceComesBack) {
  Unplug(300, {"-n", "600"});
  Device second = PlugIn(300, {"--seq-start", "350"});
  EXPECT_EQ(logger_->wait(), 0) << logger_->stderr_text();
  EXPECT_EQ(second.process->wait(), 0);

  std::vector<SampleRow> sent = testing::read_record(first_.record);
  ASSERT_EQ(sent.size(), 300u);
  const std::vector<SampleRow> sent2 = testing::read_record(second.record);
  ASSERT_EQ(sent2.size(), 300u);
  sent.insert(sent.end(), sent2.begin(), sent2.end());
  ExpectSameSamples(testing::read_logger_csv(dir_ / "out.csv"), sent,
                    /*compare_seq=*/true);

  const std::string csv = Csv();
  const std::vector<std::string> gaps = GapComments(csv);
  ASSERT_EQ(gaps.size(), 1u) << csv;
  EXPECT_NE(gaps[0].find("# reconnect: the port hung up at "), std::string::npos);
  EXPECT_NE(gaps[0].find("; reopened at "), std::string::npos) << gaps[0];
  EXPECT_NE(gaps[0].find("; 50 samples lost (seq 299 to 350)"), std::string::npos)
      << gaps[0];
  // Just before the first row of the second device.
  const std::size_t after = csv.find('\n', csv.find(gaps[0])) + 1;
  const std::string row = csv.substr(after, csv.find('\n', after) - after);
  EXPECT_EQ(row.substr(row.rfind(',') + 1), "350") << row;

  const nlohmann::json summary = Summary();
  EXPECT_EQ(summary["stop"], "--samples reached");
  EXPECT_EQ(summary["samples"], 600);
  EXPECT_EQ(summary["reconnects"], 1);
  EXPECT_EQ(summary["seq_missing"], 50);
  EXPECT_EQ(logger_->stderr_text().find("stopped: device hung up"), std::string::npos)
      << "the hang-up waited out is not why the session stopped";
}

// Ctrl-C while the port is away ends the session at once, cleanly: exit 0, every sample
// of the first device in the CSV, and the gap marked as never closed.
TEST_F(MagcalLogReconnect, CtrlCWhileWaitingEndsTheSessionCleanly) {
  Unplug(200, {});
  const auto start = std::chrono::steady_clock::now();
  logger_->signal(SIGINT);
  EXPECT_EQ(logger_->wait(), 0) << logger_->stderr_text();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 2.0) << "Ctrl-C took " << seconds << " s to end the wait";

  ExpectSameSamples(testing::read_logger_csv(dir_ / "out.csv"),
                    testing::read_record(first_.record), /*compare_seq=*/true);
  const std::vector<std::string> gaps = GapComments(Csv());
  ASSERT_EQ(gaps.size(), 1u);
  EXPECT_NE(gaps[0].find("; not back when the session stopped at "), std::string::npos)
      << gaps[0];
  EXPECT_EQ(Summary()["stop"], "interrupted");
  EXPECT_EQ(Summary()["reconnects"], 0);
}

// A device that was reset starts its sequence again: the gap says so, lost unknown.
TEST_F(MagcalLogReconnect, ADeviceResetIsNamedNotCountedAsLoss) {
  Unplug(100, {"-n", "200"});
  Device second = PlugIn(100, {});
  EXPECT_EQ(logger_->wait(), 0) << logger_->stderr_text();
  EXPECT_EQ(second.process->wait(), 0);
  const std::vector<std::string> gaps = GapComments(Csv());
  ASSERT_EQ(gaps.size(), 1u);
  EXPECT_NE(gaps[0].find("; the sequence started again (seq 0 after 99): the device was "
                         "reset, samples lost unknown"),
            std::string::npos)
      << gaps[0];
  EXPECT_EQ(testing::read_logger_csv(dir_ / "out.csv").size(), 200u);
}

// --device-fit's run cannot survive a hang-up: the two are refused together, before
// the port is opened.
TEST(MagcalLogReconnectFlags, RefusedWithDeviceFit) {
  ScratchDir dir;
  Child logger({MAGCAL_LOG_BIN, "-p", "/dev/null", "-o", dir / "out.csv", "--reconnect",
                "--device-fit"},
               dir / "log.out", dir / "log.err");
  EXPECT_EQ(logger.wait(), 3);
  EXPECT_NE(logger.stderr_text().find("--reconnect cannot be used with --device-fit"),
            std::string::npos)
      << logger.stderr_text();
}

}  // namespace
}  // namespace magcal
