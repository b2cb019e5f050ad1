#include "pty_port.h"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sys/inotify.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <utility>

namespace magcal::sim {
namespace {

double seconds(PtyPort::Clock::duration duration) {
  return std::chrono::duration<double>(duration).count();
}

bool fail(const std::string& what, std::string* error) {
  *error = what + ": " + std::strerror(errno);
  return false;
}

}  // namespace

PtyPort::~PtyPort() {
  for (const int fd : {master_, slave_, inotify_}) {
    if (fd >= 0) close(fd);
  }
}

bool PtyPort::open(bool watch_opens, std::string* error) {
  if (openpty(&master_, &slave_, nullptr, nullptr, nullptr) != 0) {
    return fail("openpty", error);
  }
  // The settings stay with the pty across opens.
  termios settings{};
  tcgetattr(slave_, &settings);
  cfmakeraw(&settings);
  settings.c_cflag |= CLOCAL | CREAD;
  tcsetattr(slave_, TCSANOW, &settings);
  fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);
  fcntl(master_, F_SETFD, FD_CLOEXEC);
  fcntl(slave_, F_SETFD, FD_CLOEXEC);
  const char* name = ttyname(slave_);
  if (name == nullptr) return fail("ttyname", error);
  path_ = name;
  if (watch_opens) {
    inotify_ = inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
    if (inotify_ < 0 || inotify_add_watch(inotify_, name, IN_OPEN) < 0) {
      return fail("inotify on " + path_, error);
    }
  }
  return true;
}

void PtyPort::set_keys(const int* keys_fd, std::function<void()> on_keys) {
  keys_fd_ = keys_fd;
  on_keys_ = std::move(on_keys);
}

short PtyPort::poll_with_keys(int fd, short events, int timeout_ms) {
  const int keys = keys_fd_ != nullptr ? *keys_fd_ : -1;
  pollfd fds[3] = {{stop_fd(), POLLIN, 0}, {fd, events, 0}, {keys, POLLIN, 0}};
  const int ready = poll(fds, 3, timeout_ms);  // negative descriptors are ignored
  if (ready <= 0) return 0;
  if (keys >= 0 && fds[2].revents != 0 && on_keys_) on_keys_();
  return fd >= 0 ? fds[1].revents : 0;
}

bool PtyPort::wait_for_reader() {
  for (;;) {
    const short revents = poll_with_keys(inotify_, POLLIN, -1);
    if (stopped()) return false;
    if (revents & POLLIN) {
      alignas(inotify_event) char events[4096];
      if (read(inotify_, events, sizeof events) > 0) return true;
    }
  }
}

bool PtyPort::wait_until(Clock::time_point deadline) {
  for (;;) {
    if (stopped()) return false;
    const double left = seconds(deadline - Clock::now());
    const int timeout_ms = left <= 0.0 ? 0 : static_cast<int>(std::ceil(left * 1000.0));
    const short revents = poll_with_keys(master_, POLLIN, timeout_ms);
    if (stopped()) return false;
    if (revents & POLLIN) {
      char input[4096];  // what the reader writes: commands, or nothing
      ssize_t n;
      while ((n = read(master_, input, sizeof input)) > 0) {
        if (input_handler_) input_handler_(input, static_cast<std::size_t>(n));
      }
    }
    if (Clock::now() >= deadline) return true;
  }
}

bool PtyPort::write_all(const std::string& bytes, bool drop_when_full,
                        WriteStats* stats) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = write(master_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return false;
    if (done == 0 && drop_when_full) {
      ++stats->dropped_full;
      return false;
    }
    ++stats->waits_full;
    const auto begin = Clock::now();
    poll_with_keys(master_, POLLOUT, 1000);
    stats->longest_wait_s =
        std::max(stats->longest_wait_s, seconds(Clock::now() - begin));
    if (stopped()) return false;
  }
  return true;
}

int PtyPort::hang_up(double drain_timeout_s) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(drain_timeout_s));
  auto empty_since = Clock::time_point::max();
  int unread = -1;
  while (!stopped()) {
    int queued = 0;
    if (ioctl(slave_, FIONREAD, &queued) != 0) break;
    const auto now = Clock::now();
    if (queued > 0) {
      empty_since = Clock::time_point::max();
    } else if (empty_since == Clock::time_point::max()) {
      empty_since = now;
    } else if (now - empty_since >= std::chrono::milliseconds(100)) {
      break;
    }
    if (now >= deadline) {
      unread = queued;
      break;
    }
    poll_with_keys(-1, 0, 5);
  }
  close(master_);
  master_ = -1;
  close(slave_);
  slave_ = -1;
  return unread;
}

}  // namespace magcal::sim
