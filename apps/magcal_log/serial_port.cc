#include "serial_port.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace magcal::logger {
namespace {

struct BaudConstant {
  int baud;
  speed_t constant;
};

constexpr BaudConstant kBaudRates[] = {
    {9600, B9600},     {19200, B19200},   {38400, B38400},   {57600, B57600},
    {115200, B115200}, {230400, B230400}, {460800, B460800}, {500000, B500000},
    {576000, B576000}, {921600, B921600},
};

std::string rates_text() {
  std::string text;
  for (const BaudConstant& rate : kBaudRates) {
    if (!text.empty()) text += ", ";
    text += std::to_string(rate.baud);
  }
  return text;
}

}  // namespace

const char* to_string(PortStatus status) {
  switch (status) {
    case PortStatus::kOk:
      return "ok";
    case PortStatus::kNotFound:
      return "not found";
    case PortStatus::kPermission:
      return "permission denied";
    case PortStatus::kInUse:
      return "in use";
    case PortStatus::kNotATerminal:
      return "not a serial port";
    case PortStatus::kUnsupportedBaud:
      return "unsupported baud rate";
    case PortStatus::kError:
      return "error";
  }
  return "error";
}

const std::vector<int>& supported_baud_rates() {
  static const std::vector<int> rates = [] {
    std::vector<int> list;
    for (const BaudConstant& rate : kBaudRates) list.push_back(rate.baud);
    return list;
  }();
  return rates;
}

bool is_supported_baud_rate(int baud) {
  const std::vector<int>& rates = supported_baud_rates();
  return std::find(rates.begin(), rates.end(), baud) != rates.end();
}

SerialPort::~SerialPort() { close(); }

PortStatus SerialPort::open(const std::string& path, int baud, std::string* message) {
  close();
  auto fail = [&](PortStatus status, const std::string& why) {
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
    *message = why;
    return status;
  };

  const BaudConstant* rate = nullptr;
  for (const BaudConstant& candidate : kBaudRates) {
    if (candidate.baud == baud) rate = &candidate;
  }
  if (rate == nullptr) {
    return fail(PortStatus::kUnsupportedBaud, "baud rate " + std::to_string(baud) +
                                                  " is not supported; use one of " +
                                                  rates_text());
  }

  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    const int error = errno;
    switch (error) {
      case ENOENT:
      case ENODEV:
      case ENXIO:
        return fail(PortStatus::kNotFound,
                    path +
                        ": no such port; is the device plugged in? (ls /dev/ttyACM* "
                        "/dev/ttyUSB*)");
      case EACCES:
      case EPERM:
        return fail(PortStatus::kPermission,
                    path +
                        ": permission denied; add yourself to the port's group (e.g. "
                        "sudo usermod -aG dialout $USER, then log in again)");
      case EBUSY:
        return fail(PortStatus::kInUse,
                    path + ": in use by another program that opened it exclusively");
      default:
        return fail(PortStatus::kError, path + ": " + std::strerror(error));
    }
  }
  if (!isatty(fd_)) {
    return fail(PortStatus::kNotATerminal, path + ": not a serial port (not a terminal)");
  }
  if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    if (error == EWOULDBLOCK) {
      return fail(PortStatus::kInUse,
                  path +
                      ": in use by another program (it holds a lock on the port; is "
                      "another magcal_log running?)");
    }
    return fail(PortStatus::kError, path + ": cannot lock: " + std::strerror(error));
  }
  if (ioctl(fd_, TIOCEXCL) != 0) {
    return fail(PortStatus::kError,
                path + ": cannot open exclusively: " + std::strerror(errno));
  }

  termios settings{};
  if (tcgetattr(fd_, &settings) != 0) {
    const int error = errno;
    ioctl(fd_, TIOCNXCL);
    return fail(PortStatus::kError,
                path + ": cannot read the port settings: " + std::strerror(error));
  }
  cfmakeraw(&settings);  // no echo, no line editing, no CR/LF translation, 8 bits
  settings.c_cflag &= ~static_cast<tcflag_t>(PARENB | CSTOPB | CSIZE | CRTSCTS);
  settings.c_cflag |= CS8 | CREAD | CLOCAL;
  settings.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  settings.c_cc[VMIN] = 1;
  settings.c_cc[VTIME] = 0;
  cfsetispeed(&settings, rate->constant);
  cfsetospeed(&settings, rate->constant);
  // TCSANOW, not TCSAFLUSH: what has already arrived is data too.
  if (tcsetattr(fd_, TCSANOW, &settings) != 0) {
    const int error = errno;
    ioctl(fd_, TIOCNXCL);
    return fail(PortStatus::kError,
                path + ": cannot configure the port: " + std::strerror(error));
  }
  // tcsetattr succeeds if any change took: read back to see that the speed did.
  termios applied{};
  if (tcgetattr(fd_, &applied) != 0 || cfgetispeed(&applied) != rate->constant) {
    ioctl(fd_, TIOCNXCL);
    return fail(PortStatus::kUnsupportedBaud,
                path + ": the driver refused " + std::to_string(baud) + " baud");
  }
  path_ = path;
  message->clear();
  return PortStatus::kOk;
}

void SerialPort::close() {
  if (fd_ < 0) return;
  // Exclusive mode outlives this descriptor on a pseudo-terminal whose other side stays
  // open: clear it so that the next open works. Errors are moot on a port going away.
  ioctl(fd_, TIOCNXCL);
  flock(fd_, LOCK_UN);
  ::close(fd_);
  fd_ = -1;
}

}  // namespace magcal::logger
