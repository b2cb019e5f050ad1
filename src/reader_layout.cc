// The Reader's layouts: a header and the units row under it, the columns of a file
// without a header, and what the report says about them (reader.h).
#include <algorithm>
#include <cstdio>

#include "accel_merge.h"
#include "fields.h"
#include "reader.h"
#include "sensor_guess.h"

namespace magcal::internal {
namespace {

// Builds the report's description of one group: names from the header fields (when
// `names` is wide enough), else "column N".
SensorColumns describe(const ColumnGroup& group, const std::vector<std::string>& names,
                       bool used) {
  SensorColumns out;
  out.sensor = group.sensor;
  for (int a = 0; a < 3; ++a) {
    const std::size_t i = group.fields[a];
    out.names[a] = i < names.size() ? names[i] : "column " + std::to_string(i + 1);
    out.columns[a] = static_cast<std::int64_t>(i) + 1;
  }
  out.units = group.common_units();
  out.used = used;
  return out;
}

// "an accelerometer", "a magnetometer".
std::string with_article(Sensor sensor) {
  return std::string(sensor == Sensor::kAccelerometer ? "an " : "a ") + to_string(sensor);
}

// "a,b,c (2,3,4)".
std::string names_and_columns(const SensorColumns& c) {
  return c.names[0] + "," + c.names[1] + "," + c.names[2] + " (" +
         std::to_string(c.columns[0]) + "," + std::to_string(c.columns[1]) + "," +
         std::to_string(c.columns[2]) + ")";
}

}  // namespace

std::string column_numbers(const std::array<std::size_t, 3>& fields) {
  return std::to_string(fields[0] + 1) + "," + std::to_string(fields[1] + 1) + "," +
         std::to_string(fields[2] + 1);
}

void Reader::SetColumns(const std::vector<std::string_view>& fields,
                        const HeaderColumns& header) {
  const std::vector<std::string> names(fields.begin(), fields.end());
  std::vector<SensorColumns>& all = report_.sensor_columns;
  all.clear();
  auto set = [&](const ColumnGroup& group, std::array<std::string, 3>* column_names,
                 std::string* units) {
    all.push_back(describe(group, names, true));
    *column_names = all.back().names;
    *units = all.back().units;
  };
  set(header.primary, &samples_.column_names, &samples_.units);
  if (header.accel)
    set(*header.accel, &samples_.accel_column_names, &samples_.accel_units);
  if (header.gyro) set(*header.gyro, &samples_.gyro_column_names, &samples_.gyro_units);
  for (const ColumnGroup& g : header.others) all.push_back(describe(g, names, false));
  std::stable_sort(all.begin(), all.end(),
                   [](const SensorColumns& a, const SensorColumns& b) {
                     return *std::min_element(a.columns.begin(), a.columns.end()) <
                            *std::min_element(b.columns.begin(), b.columns.end());
                   });
}

Reader::HeaderResult Reader::TryHeader(const std::vector<std::string_view>& fields,
                                       std::string_view line) {
  HeaderColumns header;
  if (!match_header(fields, request_, &header)) return HeaderResult::kNotHeader;
  // This line is the header: whatever is wrong with it stops reading.
  SetColumns(fields, header);
  report_.header_line =
      std::string(line.substr(0, std::min<std::size_t>(line.size(), 200)));
  report_.header_line_number = line_number_;
  const std::string where = " (header on line " + std::to_string(line_number_) + ": '" +
                            excerpt(report_.header_line) + "')";
  if (!header.error.empty()) {
    Fail(ReadReport::Status::kBadColumns, header.error + where);
    return HeaderResult::kStop;
  }
  if (!CheckChosenColumns(fields, header)) return HeaderResult::kStop;
  Layout layout;
  layout.separator = detect_separator(line);
  layout.primary = header.primary.fields;
  if (header.accel) layout.accel = header.accel->fields;
  if (header.gyro) layout.gyro = header.gyro->fields;
  layout.time = header.time;
  layout.time_scale = header.time_scale;
  layout.time_has_unit = header.time && time_unit_named(fields[*header.time]);
  // Only the primary columns must be there: a missing secondary value is NaN.
  layout.min_fields = *std::max_element(layout.primary.begin(), layout.primary.end()) + 1;
  if (!layout.time && (role_ == Role::kAccelFile || merge_ != nullptr)) {
    Fail(ReadReport::Status::kBadColumns,
         std::string(role_ == Role::kAccelFile
                         ? "no time column (t, time, t_s, time_ms...) in the "
                           "accelerometer file"
                         : "no time column (t, time, t_s, time_ms...) in the "
                           "magnetometer log") +
             where +
             ": the accelerometer file is merged onto the magnetometer's times, "
             "so both need one");
    return HeaderResult::kStop;
  }
  layout_ = layout;
  units_row_next_ = true;
  report_.layout = DescribeLayout();
  if (merge_ != nullptr && !merge_->Start()) {
    Fail(merge_->status(), merge_->message());
    return HeaderResult::kStop;
  }
  subsampler_.set_extra_vectors(int{has_accel()} + int{has_gyro()});
  for (const SensorColumns& c : report_.sensor_columns) {
    if (c.used) continue;
    if (c.sensor == request_.primary && request_.primary_choice.empty()) {
      notes_.push_back(std::string("the header names another ") + PrimaryName() + ", " +
                       names_and_columns(c) + ", not read: choose it with " +
                       columns_flag(c.sensor) + " " + std::to_string(c.columns[0]) + "," +
                       std::to_string(c.columns[1]) + "," + std::to_string(c.columns[2]));
    } else if (merge_ != nullptr && c.sensor != Sensor::kMagnetometer) {
      notes_.push_back("the " + std::string(to_string(c.sensor)) + " columns " +
                       names_and_columns(c) +
                       " of this log are not read: the accelerometer file's are");
    }
  }
  return HeaderResult::kHeader;
}

bool Reader::CheckChosenColumns(const std::vector<std::string_view>& fields,
                                const HeaderColumns& header) {
  std::vector<const ColumnGroup*> used = {&header.primary};
  if (header.accel) used.push_back(&*header.accel);
  if (header.gyro) used.push_back(&*header.gyro);
  for (const ColumnGroup* group : used) {
    if (!group->chosen) continue;
    // An accelerometer or gyroscope is never read as the magnetometer, nor the other
    // way round, even when the user points at it.
    for (std::size_t i : group->fields) {
      const std::optional<SensorAxis> axis = sensor_axis(fields[i]);
      if (axis && axis->sensor != group->sensor) {
        return Fail(ReadReport::Status::kBadColumns,
                    std::string(columns_option(group->sensor)) + ": column " +
                        std::to_string(i + 1) + " ('" + excerpt(fields[i]) + "') names " +
                        with_article(axis->sensor) + " axis, not " +
                        with_article(group->sensor) + "'s: choose it with " +
                        columns_flag(axis->sensor));
      }
    }
    for (const ColumnGroup* other : used) {
      if (other == group) continue;
      for (std::size_t i : group->fields) {
        if (std::find(other->fields.begin(), other->fields.end(), i) !=
            other->fields.end()) {
          return Fail(ReadReport::Status::kBadColumns,
                      std::string("column ") + std::to_string(i + 1) + " ('" +
                          excerpt(fields[i]) + "') is both the " +
                          to_string(group->sensor) + "'s and the " +
                          to_string(other->sensor) + "'s");
        }
      }
    }
  }
  return true;
}

bool Reader::TryUnitsRow(const std::vector<std::string_view>& fields) {
  // "s;uT;uT;uT" under "time;mag_x;mag_y;mag_z": no number, and units of the primary
  // sensor under its three columns.
  for (std::string_view f : fields) {
    double v = 0.0;
    if (parse_number(f, layout_->separator == ';', &v) != NumberKind::kNotANumber) {
      return false;
    }
  }
  auto row_units = [&fields](Sensor sensor, const std::array<std::size_t, 3>& columns) {
    std::array<std::string, 3> units;
    for (int a = 0; a < 3; ++a) {
      if (columns[a] < fields.size()) units[a] = sensor_unit(sensor, fields[columns[a]]);
    }
    return units;
  };
  const std::array<std::string, 3> primary =
      row_units(request_.primary, layout_->primary);
  if (primary[0].empty() || primary[1].empty() || primary[2].empty()) return false;
  units_row_line_ = line_number_;
  // The units the names gave stay; the row gives those the names did not.
  auto fill = [&](const std::array<std::size_t, 3>& columns,
                  const std::array<std::string, 3>& units, std::string* samples_units) {
    const std::string common =
        units[0] == units[1] && units[1] == units[2] ? units[0] : "";
    for (SensorColumns& c : report_.sensor_columns) {
      if (!c.used || c.columns[0] != static_cast<std::int64_t>(columns[0]) + 1) continue;
      if (c.units.empty()) c.units = common;
      *samples_units = c.units;
    }
  };
  fill(layout_->primary, primary, &samples_.units);
  if (layout_->accel) {
    fill(*layout_->accel, row_units(Sensor::kAccelerometer, *layout_->accel),
         &samples_.accel_units);
  }
  if (layout_->gyro) {
    fill(*layout_->gyro, row_units(Sensor::kGyroscope, *layout_->gyro),
         &samples_.gyro_units);
  }
  if (layout_->time && !layout_->time_has_unit && *layout_->time < fields.size()) {
    const double scale = time_unit_scale(fields[*layout_->time]);
    if (scale > 0.0) layout_->time_scale = scale;
  }
  report_.layout = DescribeLayout();
  return true;
}

std::string Reader::NoAccelHeader() const {
  return "no header names the accelerometer columns (acc_x, ax, 'Accel X (g)'...) and "
         "a time column" +
         (candidate_header_.empty() ? std::string(" (the file has no header)")
                                    : " (last text line before the data: line " +
                                          std::to_string(candidate_header_line_) + " '" +
                                          excerpt(candidate_header_) + "')");
}

bool Reader::StartWithoutHeader(std::size_t field_count, char separator) {
  const std::string last_text = candidate_header_.empty()
                                    ? std::string(" (the file has no header)")
                                    : " (last text line before the data: line " +
                                          std::to_string(candidate_header_line_) + " '" +
                                          excerpt(candidate_header_) + "')";
  if (role_ == Role::kAccelFile) {
    return Fail(ReadReport::Status::kBadColumns, NoAccelHeader());
  }
  const std::pair<Sensor, const ColumnChoice*> choices[] = {
      {Sensor::kMagnetometer, &request_.primary_choice},
      {Sensor::kAccelerometer, &request_.accel_choice},
      {Sensor::kGyroscope, &request_.gyro_choice}};
  for (const auto& [sensor, choice] : choices) {
    if (choice->names.empty()) continue;
    return Fail(ReadReport::Status::kBadColumns,
                std::string(columns_option(sensor)) + " " + choice->names[0] + "," +
                    choice->names[1] + "," + choice->names[2] +
                    " not found: no header line names them" + last_text);
  }
  if (merge_ != nullptr) {
    return Fail(ReadReport::Status::kBadColumns,
                "no header names a time column in the magnetometer log" + last_text +
                    ": the accelerometer file is merged onto the magnetometer's times, "
                    "so both need one");
  }
  Layout layout;
  layout.separator = separator;
  if (request_.primary_choice.indices) {
    layout.primary = *request_.primary_choice.indices;
  } else if (field_count < 3) {
    return true;  // too few fields: reported as malformed by the caller
  } else if (RefuseOtherSensors(field_count)) {
    return false;
  } else if (field_count == 3) {
    layout.primary = {0, 1, 2};
    layout.by_position = true;
  } else if (field_count == 4) {
    layout.primary = {1, 2, 3};     // a leading timestamp or sample counter...
    layout.leading_counter = true;  // ...as long as it never decreases
    layout.by_position = true;
  } else {
    return RefuseWide(field_count);
  }
  if (request_.accel_choice.indices) layout.accel = *request_.accel_choice.indices;
  if (request_.gyro_choice.indices) layout.gyro = *request_.gyro_choice.indices;
  layout.min_fields = *std::max_element(layout.primary.begin(), layout.primary.end()) + 1;
  // Names from an unrecognised header with the same width ("a,b,c" over 3 columns).
  // (With --columns indices the layout may reach past this line's fields.)
  const bool names = candidate_names_.size() == field_count;
  HeaderColumns columns;
  columns.primary.fields = layout.primary;
  if (layout.accel)
    columns.accel = ColumnGroup{Sensor::kAccelerometer, *layout.accel, {}, true};
  if (layout.gyro) columns.gyro = ColumnGroup{Sensor::kGyroscope, *layout.gyro, {}, true};
  std::vector<std::string_view> views;
  if (names) views.assign(candidate_names_.begin(), candidate_names_.end());
  SetColumns(views, columns);
  if (names) {
    report_.header_line = candidate_header_;
    report_.header_line_number = candidate_header_line_;
  }
  layout_ = layout;
  subsampler_.set_extra_vectors(int{has_accel()} + int{has_gyro()});
  return true;
}

bool Reader::RefuseOtherSensors(std::size_t field_count) {
  // A header that names no magnetometer but other sensors: the positions a header-less
  // file's magnetometer would be taken from may hold an accelerometer.
  if (candidate_names_.size() != field_count) return false;
  const std::vector<std::string_view> fields(candidate_names_.begin(),
                                             candidate_names_.end());
  std::vector<SensorColumns> found;
  for (const ColumnGroup& g : find_groups(fields)) {
    found.push_back(describe(g, candidate_names_, false));
  }
  std::string named;  // single axes of other sensors, outside any group
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const std::optional<SensorAxis> axis = sensor_axis(fields[i]);
    const bool in_group =
        std::any_of(found.begin(), found.end(), [i](const SensorColumns& c) {
          return std::find(c.columns.begin(), c.columns.end(),
                           static_cast<std::int64_t>(i) + 1) != c.columns.end();
        });
    if (axis && !in_group) {
      named += std::string(named.empty() ? "" : ", ") + to_string(axis->sensor) + " " +
               std::string(fields[i]) + " (" + std::to_string(i + 1) + ")";
    }
  }
  if (found.empty() && named.empty()) return false;
  report_.sensor_columns = found;
  std::string what;
  for (std::size_t k = 0; k < found.size(); ++k) {
    what += std::string(k == 0                                   ? ""
                        : k + 1 == found.size() && named.empty() ? " and "
                                                                 : ", ") +
            to_string(found[k].sensor) + " " + names_and_columns(found[k]);
  }
  if (!named.empty()) what += (what.empty() ? "" : ", and ") + named;
  Fail(ReadReport::Status::kBadColumns,
       "no magnetometer columns: found " + what + " in the header on line " +
           std::to_string(candidate_header_line_) + " ('" + excerpt(candidate_header_) +
           "'); " + SuggestColumns(field_count));
  return true;
}

std::string Reader::SuggestColumns(std::size_t field_count) const {
  const bool names = candidate_names_.size() == field_count;
  std::vector<std::size_t> free;  // columns no name says are something else
  for (std::size_t i = 0; i < field_count; ++i) {
    if (!names || !names_other_quantity(candidate_names_[i])) free.push_back(i);
  }
  if (free.size() >= 3) {
    std::array<std::size_t, 3> last = {free[free.size() - 3], free[free.size() - 2],
                                       free[free.size() - 1]};
    // Named x, y, z in another order ("z,y,x", as some phone apps log): in axis order.
    if (names) {
      auto letter = [this](std::size_t i) {
        const std::string name = lower(trim(candidate_names_[i]));
        return name.empty() ? '\0' : name.back();
      };
      std::array<std::size_t, 3> sorted = last;
      std::sort(sorted.begin(), sorted.end(), [&letter](std::size_t a, std::size_t b) {
        return letter(a) < letter(b);
      });
      if (letter(sorted[0]) == 'x' && letter(sorted[1]) == 'y' &&
          letter(sorted[2]) == 'z') {
        last = sorted;
      }
    }
    return "choose them with --columns (e.g. --columns " + column_numbers(last) + ")";
  }
  bool time = false;
  bool accel = false;
  for (std::size_t i = 0; names && i < field_count; ++i) {
    const std::optional<SensorAxis> axis = sensor_axis(candidate_names_[i]);
    time = time || time_scale(candidate_names_[i]) > 0.0;
    accel = accel || (axis && axis->sensor == Sensor::kAccelerometer);
  }
  if (time && accel) {
    return "with its time column it is an accelerometer log of its own: read the "
           "magnetometer's log, with this one as --accel FILE";
  }
  return "choose the magnetometer's columns with --columns";
}

bool Reader::RefuseWide(std::size_t field_count) {
  return Fail(ReadReport::Status::kBadColumns,
              (candidate_header_.empty()
                   ? "line " + std::to_string(line_number_) + " has " +
                         std::to_string(field_count) +
                         " numeric columns and no header names the magnetometer axes"
                   : "no magnetometer columns named in the header on line " +
                         std::to_string(candidate_header_line_) + " ('" +
                         excerpt(candidate_header_) + "'), and line " +
                         std::to_string(line_number_) + " has " +
                         std::to_string(field_count) + " numeric columns") +
                  ": " + SuggestColumns(field_count));
}

bool Reader::CheckNotGravity() {
  if (!layout_ || !layout_->by_position || sink_ != nullptr) return true;
  const std::optional<std::string> why = looks_like_gravity(samples_.raw);
  if (!why) return true;
  const std::string columns = column_numbers(layout_->primary);
  return Fail(ReadReport::Status::kBadColumns,
              "no header names the magnetometer, and columns " + columns +
                  " read as an accelerometer: " + *why +
                  "; if they are a magnetometer's, say so with --columns " + columns);
}

std::string Reader::DescribeLayout() const {
  std::string text = separator_name(layout_->separator);
  if (report_.header_line_number > 0) {
    text += "; header on line " + std::to_string(report_.header_line_number);
  } else {
    text += "; no header";
  }
  if (units_row_line_ > 0)
    text += "; units row on line " + std::to_string(units_row_line_);
  // "columns" are the magnetometer's; an accelerometer file says what it reads.
  text += std::string("; ") + (role_ == Role::kAccelFile ? PrimaryName() : "columns") +
          " " + samples_.column_names[0] + "," + samples_.column_names[1] + "," +
          samples_.column_names[2] + " (" + column_numbers(layout_->primary) + ")";
  if (layout_->time) text += "; time column " + std::to_string(*layout_->time + 1);
  if (!samples_.units.empty()) text += "; units " + samples_.units;
  for (const SensorColumns& c : report_.sensor_columns) {
    if (c.used && c.sensor != request_.primary) text += "; " + c.Describe();
  }
  return text;
}

}  // namespace magcal::internal
