// A serial port opened for logging: POSIX termios, raw mode, 8N1, no flow control.
//
// Opening also takes the port for this process alone: an advisory flock (so a second
// magcal_log, or any program that locks the port, is refused) and TIOCEXCL (so later
// opens by anyone but root fail with EBUSY). Both are released on close.
#ifndef MAGCAL_APPS_MAGCAL_LOG_SERIAL_PORT_H_
#define MAGCAL_APPS_MAGCAL_LOG_SERIAL_PORT_H_

#include <string>
#include <vector>

namespace magcal::logger {

enum class PortStatus {
  kOk,
  kNotFound,         // no such device
  kPermission,       // not allowed to open it (not in the dialout group?)
  kInUse,            // locked or opened exclusively by another program
  kNotATerminal,     // the path is not a serial port (a regular file, a directory...)
  kUnsupportedBaud,  // not one of supported_baud_rates()
  kError,            // any other failure, with errno's text
};

const char* to_string(PortStatus status);

// Baud rates accepted, ascending: the standard termios rates from 9600 to 921600.
const std::vector<int>& supported_baud_rates();
bool is_supported_baud_rate(int baud);

class SerialPort {
 public:
  SerialPort() = default;
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  // Opens `path` non-blocking at `baud`, raw 8N1, no flow control, receiver on, modem
  // lines ignored (CLOCAL), reads return whatever has arrived (VMIN 1, VTIME 0; use
  // poll). On failure returns the status and a sentence naming the port and what to do
  // in *message; the port stays closed.
  PortStatus open(const std::string& path, int baud, std::string* message);

  // Releases the exclusive mode and the lock, and closes. Safe to call twice.
  void close();

  int fd() const { return fd_; }
  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_SERIAL_PORT_H_
