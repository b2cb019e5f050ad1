#include "monitor.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cli.h"
#include "text.h"

namespace magcal::logger {

Monitor::Monitor(MonitorOptions options) : options_(std::move(options)) {}

Monitor::~Monitor() { stop(); }

void Monitor::start() {
  start_ = Clock::now();
  next_fit_ = Clock::now();
  next_coverage_ = Clock::now();
  thread_ = std::thread([this] { run(); });
}

void Monitor::stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

void Monitor::add(const std::vector<Eigen::Vector3f>& samples, const LineCounts& counts,
                  double elapsed_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  incoming_.insert(incoming_.end(), samples.begin(), samples.end());
  counts_ = counts;
  elapsed_s_ = elapsed_s;
}

void Monitor::post(std::string message) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // Bounded: a flood of bad lines with --verbose must not grow without limit.
    constexpr std::size_t kMaxQueued = 10000;
    if (messages_.size() < kMaxQueued) messages_.push_back(std::move(message));
  }
  wake_.notify_one();
}

Eigen::Matrix3Xd Monitor::samples() const {
  Eigen::Matrix3Xd raw(3, static_cast<Eigen::Index>(all_.size()));
  for (std::size_t i = 0; i < all_.size(); ++i) {
    raw.col(static_cast<Eigen::Index>(i)) = all_[i].cast<double>();
  }
  return raw;
}

Coverage Monitor::coverage_of(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const Calibration* calibration,
                              const CoverageOptions& options) {
  if (calibration != nullptr && raw.cols() > 0) {
    return compute_coverage(calibration->apply_batch(raw), options);
  }
  return compute_raw_coverage(raw, options);
}

void Monitor::write_stderr(const std::string& text) {
  // One write: the line is not interleaved with anything else written to stderr.
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(STDERR_FILENO, text.data() + done, text.size() - done);
    if (n <= 0) return;  // stderr gone: nothing useful to do
    done += static_cast<std::size_t>(n);
  }
}

void Monitor::update_coverage() {
  const auto begin = Clock::now();
  const Eigen::Matrix3Xd raw = samples();
  const Calibration* calibration =
      fit_.has_value() && fit_->ok() ? &fit_->calibration : nullptr;
  coverage_ = coverage_of(raw, calibration, options_.coverage);
  // The figure shown never goes back: a new centre (the live fit's, or a robust centre
  // that moved) moves some directions to other cells, but no sample is ever dropped, so
  // the sphere the device has been turned through only grows. The best figure so far is
  // the one shown and the one --until-coverage compares.
  coverage_percent_ = std::max(coverage_percent_, 100.0 * coverage_.fraction);
  std::vector<bool> covered(coverage_.counts.size());
  for (std::size_t i = 0; i < covered.size(); ++i) {
    covered[i] = coverage_.counts[i] >= options_.coverage.min_samples_per_cell;
  }
  coverage_hint_ =
      hint_hold_.update(raw.cols() == 0 ? "" : hint_words(covered),
                        std::chrono::duration<double>(Clock::now() - start_).count());
  if (options_.until_coverage_percent > 0.0 &&
      coverage_percent_ >= options_.until_coverage_percent && !coverage_reached_) {
    coverage_reached_ = true;
    if (options_.wake_fd >= 0) {
      const char byte = 'c';
      [[maybe_unused]] const ssize_t n = write(options_.wake_fd, &byte, 1);
    }
  }
  // At most 10 % of the time on this for a long recording.
  const auto spent = Clock::now() - begin;
  next_coverage_ =
      Clock::now() +
      std::max<Clock::duration>(
          10 * spent, std::chrono::duration_cast<Clock::duration>(
                          std::chrono::duration<double>(options_.tty_period_s)));
}

void Monitor::update_fit() {
  const std::int64_t n = static_cast<std::int64_t>(all_.size());
  if (n < options_.min_fit_samples) return;
  const auto begin = Clock::now();
  const std::int64_t stride = std::max<std::int64_t>(
      1, (n + options_.max_fit_samples - 1) / options_.max_fit_samples);
  Eigen::Matrix3Xd raw(3, (n + stride - 1) / stride);
  for (std::int64_t i = 0, j = 0; i < n; i += stride, ++j) {
    raw.col(j) = all_[static_cast<std::size_t>(i)].cast<double>();
  }
  fit_ = fit(raw, options_.fit);
  // With OnPoorQuality::kWarn a heading error above the limit is shown (the user is
  // still turning the device), but a fit below min_coverage is not one yet: it stays the
  // refusal it would be ("fit: ill-conditioned"), its calibration unused.
  if (fit_->ok() && !fit_->warnings.empty() &&
      fit_->coverage.fraction < options_.fit.min_coverage) {
    fit_->status = FitStatus::kIllConditioned;
    fit_->message = fit_->warnings.front();  // the coverage's sentence comes first
    fit_->warnings.clear();
  }
  const auto spent = Clock::now() - begin;
  next_fit_ = Clock::now() +
              std::max<Clock::duration>(
                  10 * spent, std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(options_.fit_period_s)));
}

LiveFigures Monitor::figures() const {
  LiveFigures figures;
  figures.counts = shown_counts_;
  figures.elapsed_s = std::chrono::duration<double>(Clock::now() - start_).count();
  figures.rate_hz = rate_hz_;
  figures.coverage_percent = coverage_percent_;
  figures.until_coverage_percent = options_.until_coverage_percent;
  figures.coverage_hint = coverage_hint_;
  figures.fit = fit_.has_value() ? &*fit_ : nullptr;
  figures.units = options_.units;
  return figures;
}

void Monitor::publish() {
  if (!options_.on_update) return;
  LiveSnapshot snapshot;
  snapshot.words = status_words(figures());
  snapshot.rate_hz = rate_hz_;
  snapshot.coverage_percent = coverage_percent_;
  snapshot.coverage_target_percent =
      coverage_target_percent(options_.until_coverage_percent);
  snapshot.samples = &all_;
  snapshot.first_new = published_;
  snapshot.fit = fit_.has_value() ? &*fit_ : nullptr;
  snapshot.coverage = &coverage_;
  options_.on_update(snapshot);
  published_ = all_.size();
}

namespace {

// Columns of the terminal on stderr; 80 when it does not say.
int terminal_columns() {
  winsize size{};
  if (ioctl(STDERR_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_col > 0) return size.ws_col;
  return 80;
}

}  // namespace

std::string Monitor::erase_area() {
  if (area_lines_ == 0) return "";
  std::string text = "\r";
  for (int i = 1; i < area_lines_; ++i) text += "\033[A";  // up to the area's first line
  area_lines_ = 0;
  return text + "\033[J";  // erase from there to the end of the screen
}

void Monitor::draw_area() {
  std::string text = erase_area();
  const std::vector<std::string> lines =
      status_words(figures()).terminal_lines(terminal_columns());
  for (std::size_t i = 0; i < lines.size(); ++i) text += (i > 0 ? "\n" : "") + lines[i];
  write_stderr(text);
  area_lines_ = static_cast<int>(lines.size());
}

void Monitor::run() {
  const auto start = start_;
  auto next_draw = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(options_.tty_period_s));
  auto next_plain = start + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(options_.plain_period_s));
  const auto tick = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(options_.tty_period_s));
  const std::string prefix = std::string(magcal_apps::program_name()) + ": ";
  bool stopping = false;
  while (!stopping) {
    std::vector<Eigen::Vector3f> incoming;
    std::vector<std::string> messages;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_until(lock, next_draw,
                       [this] { return stopping_ || !messages_.empty(); });
      incoming.swap(incoming_);
      messages.swap(messages_);
      shown_counts_ = counts_;
      stopping = stopping_;
    }
    all_.insert(all_.end(), incoming.begin(), incoming.end());

    if (!messages.empty()) {
      std::string text = erase_area();
      for (const std::string& message : messages) text += prefix + message + "\n";
      write_stderr(text);
    }
    const auto now = Clock::now();
    if (now < next_draw && !stopping) continue;
    next_draw = now + tick;

    // Rate over the last two seconds.
    rate_history_.emplace_back(now, shown_counts_.samples);
    while (rate_history_.size() > 2 &&
           now - rate_history_.front().first > std::chrono::seconds(2)) {
      rate_history_.pop_front();
    }
    const double span =
        std::chrono::duration<double>(now - rate_history_.front().first).count();
    if (span > 0.0) {
      rate_hz_ =
          static_cast<double>(shown_counts_.samples - rate_history_.front().second) /
          span;
    }
    if (stopping) {
      publish();
      break;
    }
    if (now >= next_fit_) update_fit();
    if (Clock::now() >= next_coverage_) update_coverage();
    publish();

    if (options_.style == StatusStyle::kTty) {
      draw_area();
    } else if (options_.style == StatusStyle::kPlain && Clock::now() >= next_plain) {
      const double since_start_s =
          std::chrono::duration<double>(Clock::now() - start).count();
      write_stderr(prefix + magcal_apps::format("%.0f s: ", since_start_s) +
                   status_words(figures()).line() + "\n");
      next_plain =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(options_.plain_period_s));
    }
  }
  write_stderr(erase_area());
}

}  // namespace magcal::logger
