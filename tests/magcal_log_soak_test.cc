// Soak: magcal_log takes a 1 kHz device's stream for 12 s and loses no line: 12000
// framed lines, each in the CSV with its values and sequence number, none counted bad.
//
// The device waits when the pty is full (kernel backpressure) rather than dropping, so
// that a stall of either process on a loaded CI machine cannot fail the test: what this
// checks is the logger's own pipeline (splitting, parsing, writing, flushing, the
// monitor thread's fits) over a long stream. Whether the logger keeps up in real time
// (a real UART drops what is not read) is measured by bench/log_soak.sh, with
// --drop-when-full. Labelled "slow": the ASan stage skips it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "support/pty_harness.h"

namespace magcal {
namespace {

constexpr int kRateHz = 1000;
constexpr int kSeconds = 12;
constexpr int kSamples = kRateHz * kSeconds;

TEST(MagcalLogSoak, OneKilohertzForTwelveSecondsLosesNothing) {
  testing::ScratchDir dir;
  testing::Child device(
      {MAGCAL_SIM_BIN, "--pty", "--rate", std::to_string(kRateHz), "--samples",
       std::to_string(kSamples), "--trajectory", "tumble", "--record", dir / "sent.csv"},
      dir / "sim.out", dir / "sim.err", /*stdout_pipe=*/true);
  const std::string pty = device.read_line();
  ASSERT_EQ(pty.rfind("/dev/", 0), 0u) << device.stderr_text();
  testing::Child logger({MAGCAL_LOG_BIN, "-p", pty, "-o", dir / "out.csv",
                         "--summary-json", dir / "summary.json", "--units", "uT"},
                        dir / "log.out", dir / "log.err");
  // kSeconds of streaming plus the generous deadline.
  EXPECT_EQ(logger.wait(kSeconds + testing::kTimeoutS), 4) << logger.stderr_text();
  EXPECT_EQ(device.wait(), 0);
  const std::string device_report = device.stderr_text();
  EXPECT_NE(device_report.find("dropped (reader too slow) 0,"), std::string::npos)
      << device_report;
  std::printf("soak: device: %s", device_report.c_str());

  const auto sent = testing::read_record(dir / "sent.csv");
  ASSERT_EQ(sent.size(), static_cast<std::size_t>(kSamples));
  testing::ExpectSameSamples(testing::read_logger_csv(dir / "out.csv"), sent,
                             /*compare_seq=*/true);
  const nlohmann::json summary =
      nlohmann::json::parse(testing::read_file(dir / "summary.json"), nullptr, false);
  ASSERT_FALSE(summary.is_discarded());
  EXPECT_EQ(summary["samples"], kSamples);
  EXPECT_EQ(summary["seq_missing"], 0);
  EXPECT_EQ(summary["bad_total"], 0);
  // Reported, not asserted (timing belongs in bench/): the rate the logger saw.
  std::printf("soak: %d samples, logger saw %.1f Hz over %.2f s\n", kSamples,
              summary["rate_hz"].get<double>(), summary["elapsed_s"].get<double>());
}

}  // namespace
}  // namespace magcal
