#include "magcal/plot.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "ellipsoid.h"
#include "robust_statistics.h"

namespace magcal {
namespace internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kPanel = 320.0;  // panel size, px
constexpr double kLeft = 56.0;    // plot-area margins inside a panel, px
constexpr double kRight = 14.0;
constexpr double kTop = 30.0;
constexpr double kBottom = 40.0;
constexpr double kLegend = 150.0;  // the coverage map's legend, px
constexpr int kTitleChars = 95;    // a title line: 16 px bold across the figure
constexpr int kNoteChars = 160;    // a line of 11 px text across the figure
constexpr int kOutlineVertices = 96;
constexpr int kMapColumns = 144;  // coverage raster: 2.5 degrees of longitude
constexpr int kMapRows = 72;      // and 1/36 of z per pixel
constexpr int kHistogramBins = 41;

std::string fmt(const char* format, double value) {
  char text[48];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

std::string px(double value) { return fmt("%.1f", value); }

std::string escape_xml(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        // Control characters are not allowed in XML 1.0 text.
        out += (static_cast<unsigned char>(c) < 0x20 && c != '\t') ? '?' : c;
    }
  }
  return out;
}

std::string text_element(double x, double y, const std::string& text,
                         const char* extra = "") {
  return "<text x=\"" + px(x) + "\" y=\"" + px(y) + "\"" + extra + ">" +
         escape_xml(text) + "</text>\n";
}

// Tick positions at a 1-2-5 step, about `target` of them across [lo, hi].
std::vector<double> nice_ticks(double lo, double hi, int target) {
  const double raw_step = (hi - lo) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw_step)));
  double step = magnitude;
  for (double factor : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    step = factor * magnitude;
    if (step >= raw_step) break;
  }
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) {
    ticks.push_back(std::fabs(t) < 1e-12 * step ? 0.0 : t);
  }
  return ticks;
}

// Axis-aligned map from data to pixels inside one panel's plot area.
struct Frame {
  double x0, y0, width, height;   // plot area, px
  double lo_x, hi_x, lo_y, hi_y;  // data range
  double x(double v) const { return x0 + (v - lo_x) / (hi_x - lo_x) * width; }
  double y(double v) const { return y0 + height - (v - lo_y) / (hi_y - lo_y) * height; }
};

// Panel title, frame, ticks and axis labels.
std::string axes(const Frame& f, const std::string& title, const std::string& x_label,
                 const std::string& y_label) {
  std::string out;
  out += text_element(f.x0 + f.width / 2, f.y0 - 10, title, " class=\"title\"");
  out += "<rect class=\"frame\" x=\"" + px(f.x0) + "\" y=\"" + px(f.y0) + "\" width=\"" +
         px(f.width) + "\" height=\"" + px(f.height) + "\"/>\n";
  for (double t : nice_ticks(f.lo_x, f.hi_x, 5)) {
    out +=
        "<path class=\"tick\" d=\"M" + px(f.x(t)) + " " + px(f.y0 + f.height) + "v4\"/>";
    out += text_element(f.x(t), f.y0 + f.height + 15, fmt("%g", t), " class=\"tx\"");
  }
  for (double t : nice_ticks(f.lo_y, f.hi_y, 5)) {
    out += "<path class=\"tick\" d=\"M" + px(f.x0) + " " + px(f.y(t)) + "h-4\"/>";
    out += text_element(f.x0 - 6, f.y(t) + 4, fmt("%g", t), " class=\"ty\"");
  }
  out += text_element(f.x0 + f.width / 2, f.y0 + f.height + 32, x_label, " class=\"tx\"");
  out += "<text class=\"tx\" transform=\"translate(" + px(f.x0 - 46) + " " +
         px(f.y0 + f.height / 2) + ") rotate(-90)\">" + escape_xml(y_label) + "</text>\n";
  return out;
}

// One projection panel: decimated points and a closed outline (both 2 x K, data units),
// on equal axes that hold both.
std::string scatter_panel(double x0, double y0, const Eigen::Matrix2Xd& points,
                          const Eigen::Matrix2Xd& outline, const std::string& title,
                          const std::string& x_label, const std::string& y_label,
                          const char* outline_class) {
  Eigen::Vector2d lo = outline.rowwise().minCoeff();
  Eigen::Vector2d hi = outline.rowwise().maxCoeff();
  if (points.cols() > 0) {
    lo = lo.cwiseMin(points.rowwise().minCoeff());
    hi = hi.cwiseMax(points.rowwise().maxCoeff());
  }
  const Eigen::Vector2d centre = (lo + hi) / 2;
  const double half = std::max(0.53 * (hi - lo).maxCoeff(), 1e-9 * (1.0 + centre.norm()));
  Frame f{x0 + kLeft,
          y0 + kTop,
          kPanel - kLeft - kRight,
          kPanel - kTop - kBottom,
          centre.x() - half,
          centre.x() + half,
          centre.y() - half,
          centre.y() + half};
  std::string out = "<g>\n" + axes(f, title, x_label, y_label);
  out += "<path class=\"points\" d=\"";
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    out += "M" + px(f.x(points(0, i))) + " " + px(f.y(points(1, i))) + "h0";
  }
  out += "\"/>\n<path class=\"" + std::string(outline_class) + "\" d=\"";
  for (Eigen::Index i = 0; i < outline.cols(); ++i) {
    out += (i == 0 ? "M" : "L") + px(f.x(outline(0, i))) + " " + px(f.y(outline(1, i)));
  }
  out += "Z\"/>\n</g>\n";
  return out;
}

// Outline of the projection onto axes (a, b) of the ellipsoid {c + A u : |u| <= 1}: the
// ellipse {y : y^T S^-1 y <= 1} with S = (P A)(P A)^T, traced as c + L (cos t, sin t)
// where L L^T = S.
Eigen::Matrix2Xd projected_outline(const Eigen::Vector3d& centre,
                                   const Eigen::Matrix3d& A, int a, int b) {
  Eigen::Matrix<double, 2, 3> PA;
  PA.row(0) = A.row(a);
  PA.row(1) = A.row(b);
  const Eigen::Matrix2d L = (PA * PA.transpose()).llt().matrixL();
  Eigen::Matrix2Xd outline(2, kOutlineVertices);
  for (int k = 0; k < kOutlineVertices; ++k) {
    const double t = 2 * kPi * k / kOutlineVertices;
    outline.col(k) = Eigen::Vector2d(centre(a), centre(b)) +
                     L * Eigen::Vector2d(std::cos(t), std::sin(t));
  }
  return outline;
}

// The fill of a coverage cell holding `count` samples, the most in a cell being
// `max_count`: white when empty, then shaded by log count, so that one sample differs
// from none and many from few.
std::string shade(int count, int max_count) {
  if (count == 0) return "#ffffff";
  const double level = 0.15 + 0.85 * std::log1p(count) / std::log1p(max_count);
  char colour[16];
  std::snprintf(colour, sizeof(colour), "#%02x%02x%02x",
                static_cast<int>(235 - 200 * level), static_cast<int>(240 - 150 * level),
                250);
  return colour;
}

// The coverage map's legend at (x, y): a swatch for a few counts from the most in a
// cell down to 1 (the shading is by log count), and the crossed white of an empty cell.
std::string coverage_legend(double x, double y, int max_count) {
  std::string out = text_element(x, y + 9, "samples per cell:");
  std::vector<int> counts;
  for (const double power : {1.0, 0.75, 0.5, 0.25, 0.0}) {
    const int count = static_cast<int>(std::lround(std::pow(max_count, power)));
    if (counts.empty() || count < counts.back()) counts.push_back(count);
  }
  double row = y + 20;
  auto swatch = [&](const std::string& fill, const std::string& label) {
    out += "<rect class=\"swatch\" x=\"" + px(x) + "\" y=\"" + px(row) +
           "\" width=\"12\" height=\"12\" fill=\"" + fill + "\"/>";
    out += text_element(x + 18, row + 10, label);
    row += 18;
  };
  for (const int count : counts) {
    swatch(shade(count, max_count),
           std::to_string(count) + (count == 1 ? " sample" : ""));
  }
  swatch("#ffffff", "empty: the field never");
  out += "<path class=\"empty key\" d=\"M" + px(x + 2) + " " + px(row - 16) +
         "l8 8m0 -8l-8 8\"/>\n";
  out += text_element(x + 18, row - 8 + 14, "pointed there");
  return out;
}

// Equal-area map of the cells' sample counts (the direction around the Z axis across,
// its Z component up), empty cells crossed, and the legend of its shading on the right.
std::string coverage_panel(double x0, double y0, double width, const Coverage& coverage,
                           int cells) {
  Frame f{x0 + kLeft,
          y0 + kTop,
          width - kLeft - kRight - kLegend,
          kPanel - kTop - kBottom,
          -180.0,
          180.0,
          -1.0,
          1.0};
  std::string out = "<g>\n";
  const int max_count =
      std::max(1, *std::max_element(coverage.counts.begin(), coverage.counts.end()));
  // Raster in (longitude, z): a pixel belongs to the cell of its centre; runs of one cell
  // along a row become one rectangle. Pixel sums give each cell's on-map centroid.
  std::vector<double> sum_x(cells, 0.0), sum_y(cells, 0.0), pixels(cells, 0.0);
  const double cell_w = f.width / kMapColumns, cell_h = f.height / kMapRows;
  // Cell borders: vertical where a row's run changes cell, horizontal where a pixel's
  // cell differs from the one above it (merged along the row).
  std::string borders;
  std::vector<int> row_above(kMapColumns, -1), row_cells(kMapColumns, -1);
  for (int row = 0; row < kMapRows; ++row) {
    const double z = 1.0 - (row + 0.5) * 2.0 / kMapRows;
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    int run_start = 0, run_cell = -1;
    for (int column = 0; column <= kMapColumns; ++column) {
      int cell = -1;
      if (column < kMapColumns) {
        const double lon = -kPi + (column + 0.5) * 2.0 * kPi / kMapColumns;
        cell = coverage_cell(Eigen::Vector3d(rho * std::cos(lon), rho * std::sin(lon), z),
                             cells);
        row_cells[column] = cell;
        sum_x[cell] += column + 0.5;
        sum_y[cell] += row + 0.5;
        pixels[cell] += 1.0;
      }
      if (cell == run_cell) continue;
      if (run_cell >= 0) {
        out += "<rect x=\"" + px(f.x0 + run_start * cell_w) + "\" y=\"" +
               px(f.y0 + row * cell_h) + "\" width=\"" +
               px((column - run_start) * cell_w + 0.3) + "\" height=\"" +
               px(cell_h + 0.3) + "\" fill=\"" +
               shade(coverage.counts[run_cell], max_count) + "\"/>";
      }
      if (run_cell >= 0 && cell >= 0) {
        borders += "M" + px(f.x0 + column * cell_w) + " " + px(f.y0 + row * cell_h) +
                   "v" + px(cell_h);
      }
      run_start = column;
      run_cell = cell;
    }
    out += "\n";
    for (int column = 0; row > 0 && column < kMapColumns;) {
      if (row_cells[column] == row_above[column]) {
        ++column;
        continue;
      }
      const int start = column;
      while (column < kMapColumns && row_cells[column] != row_above[column]) ++column;
      borders += "M" + px(f.x0 + start * cell_w) + " " + px(f.y0 + row * cell_h) + "h" +
                 px((column - start) * cell_w);
    }
    row_above = row_cells;
  }
  out += "<path class=\"borders\" d=\"" + borders + "\"/>\n";
  out += "<path class=\"empty\" d=\"";
  for (int cell = 0; cell < cells; ++cell) {
    if (coverage.counts[cell] > 0 || pixels[cell] == 0.0) continue;
    const double cx = f.x0 + sum_x[cell] / pixels[cell] * cell_w;
    const double cy = f.y0 + sum_y[cell] / pixels[cell] * cell_h;
    out += "M" + px(cx - 4) + " " + px(cy - 4) + "l8 8m0 -8l-8 8";
  }
  out += "\"/>\n";
  const std::string title =
      "coverage of field directions: " + std::to_string(coverage.cells_covered) + " of " +
      std::to_string(coverage.cells) + " cells (" +
      fmt("%.0f", 100.0 * coverage.fraction) + " %), x = empty";
  out += axes(f, title, "direction around the Z axis, degrees (0 = +X, 90 = +Y)",
              "Z part of the direction (+1 = +Z)");
  out += coverage_legend(f.x0 + f.width + 14, f.y0, max_count);
  out += "</g>\n";
  return out;
}

// Histogram of |h| / field - 1 (in %) over every sample.
// The three axis-pair panels (XY, XZ, YZ) of `points` (3 x N, in `units`) in a row at
// height y0, each with the outline of the ellipsoid { centre + axes u, |u| = 1 };
// title_of(a, b) titles the panel of axes a and b.
template <typename TitleOf>
std::string pair_panels(double y0, const Eigen::Matrix3Xd& points,
                        const std::string& units, const Eigen::Vector3d& centre,
                        const Eigen::Matrix3d& axes, const char* outline_class,
                        TitleOf title_of) {
  const char* names = "XYZ";
  const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  std::string out;
  for (int p = 0; p < 3; ++p) {
    const int a = pairs[p][0], b = pairs[p][1];
    Eigen::Matrix2Xd projected(2, points.cols());
    projected.row(0) = points.row(a);
    projected.row(1) = points.row(b);
    const std::string x_label = std::string(1, names[a]) + " (" + units + ")";
    const std::string y_label = std::string(1, names[b]) + " (" + units + ")";
    out += scatter_panel(p * kPanel, y0, projected, projected_outline(centre, axes, a, b),
                         title_of(names[a], names[b]), x_label, y_label, outline_class);
  }
  return out;
}

std::string histogram_panel(double x0, double y0, const std::vector<double>& residual_pct,
                            const std::string& magnitude) {
  double sum_sq = 0.0;
  for (double r : residual_pct) sum_sq += r * r;
  const double rms = std::sqrt(sum_sq / residual_pct.size());
  // +-4 RMS holds all but far outliers; those are counted in the edge bins.
  const double half = std::max(4.0 * rms, 1e-6);
  std::vector<int> bins(kHistogramBins, 0);
  for (double r : residual_pct) {
    const int bin =
        static_cast<int>(std::floor((r + half) / (2 * half) * kHistogramBins));
    ++bins[std::clamp(bin, 0, kHistogramBins - 1)];
  }
  const int top = *std::max_element(bins.begin(), bins.end());
  Frame f{x0 + kLeft,
          y0 + kTop,
          kPanel - kLeft - kRight,
          kPanel - kTop - kBottom,
          -half,
          half,
          0.0,
          1.05 * top};
  std::string out = "<g>\n<path class=\"bars\" d=\"";
  const double bin_width = 2 * half / kHistogramBins;
  for (int b = 0; b < kHistogramBins; ++b) {
    if (bins[b] == 0) continue;
    const double left = -half + b * bin_width;
    out += "M" + px(f.x(left)) + " " + px(f.y(0)) + "V" + px(f.y(bins[b])) + "H" +
           px(f.x(left + bin_width)) + "V" + px(f.y(0)) + "Z";
  }
  out += "\"/>\n";
  out +=
      axes(f, magnitude + ", RMS " + fmt("%.3g", rms) + " %", "residual (%)", "samples");
  out += "</g>\n";
  return out;
}

}  // namespace
}  // namespace internal

bool PlotOptions::Validate(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (max_points < 10) return fail("max_points must be at least 10");
  std::string why;
  if (!coverage.Validate(&why)) {
    if (error != nullptr) *error = "coverage: " + why;
    return false;
  }
  return true;
}

namespace internal {
namespace {

// What the report calls the calibration it draws.
struct Labels {
  std::string outline;     // of the raw panels' outline: "fitted ellipsoid"
  std::string calibrated;  // of the second row: "calibrated"
  std::string magnitude;   // of |h| in the histogram: "|h| / field - 1"
};

// `text` in lines of at most `width` characters, broken at spaces (a longer word is a
// line of its own).
std::vector<std::string> wrap(const std::string& text, std::size_t width) {
  std::vector<std::string> lines(1);
  std::size_t at = 0;
  while (at < text.size()) {
    std::size_t end = text.find(' ', at);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(at, end - at);
    if (!lines.back().empty() && lines.back().size() + 1 + word.size() > width) {
      lines.emplace_back();
    }
    lines.back() += (lines.back().empty() ? "" : " ") + word;
    at = end + 1;
  }
  return lines;
}

// The title block: the title (16 px bold) and the note under it, each wrapped to the
// figure's width. Returns its height, px, and appends it to *out.
double header_block(const std::string& title, const std::string& note, std::string* out) {
  double y = 24;
  for (const std::string& line : wrap(title, kTitleChars)) {
    *out += text_element(12, y, line, " class=\"head\"");
    y += 20;
  }
  y += 2;
  for (const std::string& line : wrap(note, kNoteChars)) {
    *out += text_element(12, y, line);
    y += 15;
  }
  return y + 3;
}

// The columns of `raw` that are finite.
Eigen::Matrix3Xd finite_columns(const Eigen::Ref<const Eigen::Matrix3Xd>& raw) {
  std::vector<Eigen::Index> finite;
  finite.reserve(raw.cols());
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    if (raw.col(i).allFinite()) finite.push_back(i);
  }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(finite.size()));
  for (std::size_t k = 0; k < finite.size(); ++k) {
    out.col(static_cast<Eigen::Index>(k)) = raw.col(finite[k]);
  }
  return out;
}

// The report of the finite samples `raw` (of `total` columns given) under `calibration`.
std::string render(const Eigen::Matrix3Xd& raw, Eigen::Index total,
                   const Calibration& calibration, const PlotOptions& options,
                   const Labels& labels) {
  const Eigen::Index n = raw.cols();
  const Eigen::Matrix3Xd calibrated = calibration.apply_batch(raw);
  // Evenly spaced in input order: keeps the trajectory's gaps visible.
  const Eigen::Index drawn = std::min<Eigen::Index>(n, options.max_points);
  Eigen::Matrix3Xd raw_drawn(3, drawn), calibrated_drawn(3, drawn);
  for (Eigen::Index k = 0; k < drawn; ++k) {
    const Eigen::Index i = k * n / drawn;
    raw_drawn.col(k) = raw.col(i);
    calibrated_drawn.col(k) = calibrated.col(i);
  }

  const double field = calibration.field_strength;
  const Eigen::Matrix3d ellipsoid_axes = calibration.ellipsoid_shape();
  const Eigen::Matrix3d sphere_axes = field * Eigen::Matrix3d::Identity();
  const std::string raw_units =
      calibration.raw_units.empty() ? "raw" : calibration.raw_units;
  const std::string field_units =
      calibration.field_units.empty() ? raw_units : calibration.field_units;
  std::string note = std::to_string(n) + " samples";
  if (drawn < n) note += ", " + std::to_string(drawn) + " drawn per panel";
  if (n < total) note += ", " + std::to_string(total - n) + " non-finite skipped";
  if (!options.subtitle.empty()) note = options.subtitle + "; " + note;
  std::string head;
  const double top = header_block(options.title, note, &head);

  std::string out;
  const double width = 3 * kPanel, height = top + 3 * kPanel;
  out += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + px(width) +
         "\" height=\"" + px(height) + "\" viewBox=\"0 0 " + px(width) + " " +
         px(height) + "\">\n";
  out += "<title>" + escape_xml(options.title) + "</title>\n";
  out +=
      "<style>text{font:11px sans-serif;fill:#222}.title{font-size:12px;"
      "text-anchor:middle}.tx{text-anchor:middle}.ty{text-anchor:end}"
      ".head{font-size:16px;font-weight:bold}.frame{fill:none;stroke:#888}"
      ".tick{stroke:#888}.points{fill:none;stroke:#1f5fbf;stroke-width:2;"
      "stroke-linecap:round;stroke-opacity:0.5}.fit{fill:none;stroke:#d62728;"
      "stroke-width:1.5}.circle{fill:none;stroke:#2ca02c;stroke-width:1.5}"
      ".borders{fill:none;stroke:#fff;stroke-width:0.8}.empty{fill:none;stroke:#d62728;"
      "stroke-width:1.5}.bars{fill:#1f5fbf}.swatch{stroke:#888;stroke-width:0.5}"
      "</style>\n";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n" + head;

  out += "<g id=\"raw\">\n";
  out += pair_panels(top, raw_drawn, raw_units, calibration.offset, ellipsoid_axes, "fit",
                     [&labels](char a, char b) {
                       return std::string("raw ") + a + b + " and " + labels.outline;
                     });
  out += "</g>\n<g id=\"calibrated\">\n";
  const std::string circle = ", circle |h| = " + fmt("%.4g", field);
  out += pair_panels(
      top + kPanel, calibrated_drawn, field_units, Eigen::Vector3d::Zero(), sphere_axes,
      "circle", [&](char a, char b) { return labels.calibrated + " " + a + b + circle; });
  out += "</g>\n<g id=\"coverage\">\n";
  const Coverage coverage = compute_coverage(calibrated, options.coverage);
  out +=
      coverage_panel(0, top + 2 * kPanel, 2 * kPanel, coverage, options.coverage.cells);
  out += "</g>\n<g id=\"residuals\">\n";
  std::vector<double> residual_pct(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    residual_pct[k] = 100.0 * (calibrated.col(k).norm() / field - 1.0);
  }
  out += histogram_panel(2 * kPanel, top + 2 * kPanel, residual_pct, labels.magnitude);
  out += "</g>\n</svg>\n";
  return out;
}

// Checks the options and keeps the finite columns of `raw`; false with *error when the
// options are invalid or no column is finite.
bool prepare(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const PlotOptions& options,
             Eigen::Matrix3Xd* finite, std::string* error) {
  std::string why;
  if (!options.Validate(&why)) {
    if (error != nullptr) *error = "plot options: " + why;
    return false;
  }
  *finite = finite_columns(raw);
  if (finite->cols() == 0) {
    if (error != nullptr) *error = "nothing to plot: no finite sample";
    return false;
  }
  return true;
}

}  // namespace
}  // namespace internal

bool plot_svg(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
              const Calibration& calibration, const PlotOptions& options,
              std::string* svg, std::string* error) {
  using namespace internal;
  Eigen::Matrix3Xd finite;
  if (!prepare(raw, options, &finite, error)) return false;
  std::string why;
  if (!calibration.Validate(&why)) {
    if (error != nullptr) *error = "cannot plot the calibration: " + why;
    return false;
  }
  const Labels labels =
      options.refused_fit
          ? Labels{"refused fit", "refused fit applied:", "|h| / field - 1"}
          : Labels{"fitted ellipsoid", "calibrated", "|h| / field - 1"};
  *svg = render(finite, raw.cols(), calibration, options, labels);
  return true;
}

bool plot_raw_svg(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                  const std::string& raw_units, const PlotOptions& options,
                  std::string* svg, std::string* error) {
  using namespace internal;
  Eigen::Matrix3Xd finite;
  if (!prepare(raw, options, &finite, error)) return false;
  // The centre compute_raw_coverage() uses, and the median distance from it.
  Calibration centred;
  centred.offset = robust_centre(finite);
  std::vector<double> distances(static_cast<std::size_t>(finite.cols()));
  for (Eigen::Index i = 0; i < finite.cols(); ++i) {
    distances[static_cast<std::size_t>(i)] = (finite.col(i) - centred.offset).norm();
  }
  centred.field_strength = median_in_place(&distances);
  centred.raw_units = raw_units;
  centred.field_units = raw_units;
  std::string why;
  if (!centred.Validate(&why)) {
    if (error != nullptr)
      *error = "nothing to plot: the samples have no spread (" + why + ")";
    return false;
  }
  *svg =
      render(finite, raw.cols(), centred, options,
             Labels{"sphere about the centre", "centred", "|m - centre| / median - 1"});
  return true;
}

}  // namespace magcal
