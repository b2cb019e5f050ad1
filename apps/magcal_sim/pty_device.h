// magcal_sim --pty: a simulated magnetometer on a pseudo-terminal.
//
// Opens a pty pair, prints the slave's path (e.g. /dev/pts/5) as the first line on
// stdout, waits until a program opens it, then streams simulated samples in the line
// protocol of magcal/protocol.h at a fixed rate. Faults are injected on a schedule
// (--fault KIND@INDEX[:COUNT]), at random (--fault-rate), or on demand by keys on stdin.
// Every sample line sent intact is recorded (--record) so that a test can compare what
// the logger wrote with what the device sent, value by value. The device also answers
// the on-device calibration's commands (s, e, z, g; docs/protocol.md) that the reader
// writes to the pty, with the firmware's own run (device_calibration.h).
//
// The pieces: faults.h names the faults, device_model.h makes the bytes of the samples
// and faults, pty_port.h is the pty and its waits, and this file's Device (pty_device.cc)
// decides what is due when. A stop (SIGINT, SIGTERM, SIGHUP or the 'q' key) comes
// through stop_signals.h.
#ifndef MAGCAL_APPS_MAGCAL_SIM_PTY_DEVICE_H_
#define MAGCAL_APPS_MAGCAL_SIM_PTY_DEVICE_H_

#include <array>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "device_model.h"
#include "faults.h"
#include "magcal/simulate.h"
#include "pty_port.h"

namespace magcal::sim {

struct PtyOptions {
  LineProtocol protocol = LineProtocol::kFramed;
  // Samples per second. 100 Hz: the AK8963's continuous mode 2.
  double rate_hz = 100.0;
  // Samples to stream (each consumed by a drop/checksum/partial/value fault counts);
  // 0 streams until stopped.
  std::int64_t samples = 0;
  // First framed sequence number (to exercise the uint32 wrap).
  std::uint32_t first_seq = 0;
  std::vector<ScheduledFault> faults;
  // Probability per sample of a random fault (not a hang-up), in [0, 1].
  double fault_rate = 0.0;
  // Wait for a program to open the pty before streaming (as a board that starts on DTR).
  bool wait_for_reader = true;
  // After the last sample: hang up (close the pty) or stay open, idle, until a signal.
  bool hang_up_at_end = true;
  // When the pty's buffer is full (the reader is not keeping up): drop the line and count
  // it, as a real UART would, or wait for room.
  bool drop_when_full = false;
  // Read fault keys from stdin.
  bool keys = true;
  // A CSV "seq,x,y,z" of every sample line sent intact, values as sent; empty: none.
  std::string record_path;
  bool force = false;  // overwrite record_path
  // Before a hang-up, wait at most this long for the reader to take what was sent, so
  // that the kernel does not discard it on close, seconds.
  double drain_timeout_s = 10.0;
  // The simulation (truth, trajectory, noise, seed). Its `samples` is ignored: samples
  // are simulated in chunks as they are streamed.
  SimulationOptions simulation;
};

struct PtyReport {
  std::int64_t samples_sent = 0;      // sample lines sent intact
  std::int64_t samples_consumed = 0;  // sample indices used (sent, or consumed by faults)
  WriteStats writes;                  // lines dropped or delayed by a slow reader
  std::array<std::int64_t, static_cast<int>(FaultKind::kCount)> faults{};
  bool hung_up = false;
  double elapsed_s = 0.0;
  std::string message;  // why it stopped
};

// Runs the device; prints the pty path on `path_out` (flushed). Returns 0 after the
// last sample or a signal, 1 on a system error (with *error).
int run_pty_device(const PtyOptions& options, std::FILE* path_out, PtyReport* report,
                   std::string* error);

}  // namespace magcal::sim

#endif  // MAGCAL_APPS_MAGCAL_SIM_PTY_DEVICE_H_
