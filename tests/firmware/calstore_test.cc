// The calibration store in flash (firmware/app/calstore.c) against a simulated LPC1768
// flash that follows the IAP rules (UM10360 ch. 32) and can lose power at any byte of an
// erase or a write: a blank, torn, old or invalid record is "no calibration", a power
// cut never loses the previous calibration, clear erases it.
#include "calstore.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "iap.h"
#include "sim_flash.h"

namespace magcal::firmware_test {
namespace {

static_assert(offsetof(CalstoreRecord, magic) == 0);
static_assert(offsetof(CalstoreRecord, version) == 4);
static_assert(offsetof(CalstoreRecord, length) == 6);
static_assert(offsetof(CalstoreRecord, sequence) == 8);
static_assert(offsetof(CalstoreRecord, calibration) == 12);
static_assert(offsetof(CalstoreRecord, calibration.aligned) == 64);
static_assert(offsetof(CalstoreRecord, calibration.alignment) == 68);
static_assert(offsetof(CalstoreRecord, predicted_heading_error_deg) == 104);
static_assert(offsetof(CalstoreRecord, coverage) == 108);
static_assert(offsetof(CalstoreRecord, samples) == 112);
static_assert(offsetof(CalstoreRecord, crc) == 116);
static_assert(sizeof(CalstoreRecord) == 120);

FirmwareCalibration calibration(float scale) {
  FirmwareCalibration c{};
  c.offset[0] = -14.27f * scale;
  c.offset[1] = 0.37f;
  c.offset[2] = -74.57f;
  const float w[3][3] = {
      {1.02f, 0.01f, -0.02f}, {0.01f, 0.98f, 0.03f}, {-0.02f, 0.03f, 1.0f}};
  std::memcpy(c.soft_iron, w, sizeof w);
  c.field_strength = 46.0f;
  return c;
}

void ExpectSame(const FirmwareCalibration& a, const FirmwareCalibration& b) {
  EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);
}

CalstoreStatus save(SimFlash& sim, const FirmwareCalibration& c,
                    int* flash_status = nullptr) {
  return calstore_save(sim.flash(), &kDefaultCalstoreLayout, &c, 0.05f, 0.98f, 3000,
                       flash_status);
}

CalstoreStatus load(SimFlash& sim, CalstoreRecord* record) {
  return calstore_load(sim.flash(), &kDefaultCalstoreLayout, record);
}

TEST(Calstore, Crc32IsZlibs) {
  EXPECT_EQ(calstore_crc32("123456789", 9), 0xCBF43926u);  // the standard check value
  EXPECT_EQ(calstore_crc32("", 0), 0u);
}

TEST(Calstore, BlankFlashHasNoCalibration) {
  SimFlash sim;
  CalstoreRecord record;
  EXPECT_EQ(load(sim, &record), CALSTORE_EMPTY);
}

TEST(Calstore, SavedCalibrationComesBackAfterAReset) {
  SimFlash sim;
  ASSERT_EQ(save(sim, calibration(1.0f)), CALSTORE_OK);
  CalstoreRecord record;
  ASSERT_EQ(load(sim, &record), CALSTORE_OK);
  ExpectSame(record.calibration, calibration(1.0f));
  EXPECT_EQ(record.sequence, 1u);
  EXPECT_EQ(record.samples, 3000u);
  EXPECT_FLOAT_EQ(record.predicted_heading_error_deg, 0.05f);
  EXPECT_FLOAT_EQ(record.coverage, 0.98f);
  EXPECT_FALSE(sim.programmed_twice());
}

TEST(Calstore, SavesTakeTurnsAndTheNewestWins) {
  SimFlash sim;
  for (int i = 1; i <= 5; ++i) {
    ASSERT_EQ(save(sim, calibration(static_cast<float>(i))), CALSTORE_OK);
    CalstoreRecord record;
    ASSERT_EQ(load(sim, &record), CALSTORE_OK);
    ExpectSame(record.calibration, calibration(static_cast<float>(i)));
    EXPECT_EQ(record.sequence, static_cast<uint32_t>(i));
  }
  // Record i went to sector (i - 1) % 2: the previous one is still there.
  CalstoreRecord previous;
  std::memcpy(&previous, sim.sector(kDefaultCalstoreLayout.sector[0]).data(),
              sizeof previous);
  EXPECT_EQ(previous.sequence, 5u);
  std::memcpy(&previous, sim.sector(kDefaultCalstoreLayout.sector[1]).data(),
              sizeof previous);
  EXPECT_EQ(previous.sequence, 4u);
  EXPECT_FALSE(sim.programmed_twice());
}

TEST(Calstore, APowerCutAnywhereKeepsTheOldCalibrationOrTheNew) {
  // Old record A in place, then a save of B loses power after k bytes of flash work:
  // every k through the erase (32768 bytes) and the write (256), and a few after. The
  // next boot must load A or B, never nothing or garbage.
  constexpr unsigned kSeed = 99;
  std::mt19937 pick(kSeed);
  std::vector<long> cuts;
  for (long k = 0; k < 300; ++k) cuts.push_back(k);  // early in the erase
  for (int i = 0; i < 300; ++i) cuts.push_back(static_cast<long>(pick() % kSectorBytes));
  for (long k = kSectorBytes - 8; k < kSectorBytes + 256 + 8; ++k) cuts.push_back(k);
  int old_kept = 0, new_kept = 0;
  for (std::size_t i = 0; i < cuts.size(); ++i) {
    SimFlash sim;
    ASSERT_EQ(save(sim, calibration(1.0f)), CALSTORE_OK);
    // A second save first, so that the cut also hits a sector that held a record.
    if (i % 2 == 1) ASSERT_EQ(save(sim, calibration(1.0f)), CALSTORE_OK);
    sim.cut_power_after(cuts[i], kSeed + static_cast<unsigned>(i));
    const CalstoreStatus status = save(sim, calibration(2.0f));
    sim.restore_power();
    CalstoreRecord record;
    ASSERT_EQ(load(sim, &record), CALSTORE_OK) << "cut after " << cuts[i] << " bytes";
    const FirmwareCalibration old_one = calibration(1.0f), new_one = calibration(2.0f);
    const bool is_old = std::memcmp(&record.calibration, &old_one, sizeof old_one) == 0;
    const bool is_new = std::memcmp(&record.calibration, &new_one, sizeof new_one) == 0;
    EXPECT_TRUE(is_old || is_new) << "cut after " << cuts[i];
    // The erase takes the first kSectorBytes bytes of work, then the write's byte j is
    // work kSectorBytes + j: the new record once its 80 bytes are written (the rest of
    // the page is 0xFF padding, which an erased page already holds), else the old one.
    // A cut in the record's last byte may leave it right by chance.
    const long complete = kSectorBytes + static_cast<long>(sizeof(CalstoreRecord));
    if (cuts[i] < complete - 1) EXPECT_TRUE(is_old) << "cut after " << cuts[i];
    if (cuts[i] >= complete) EXPECT_TRUE(is_new) << "cut after " << cuts[i];
    if (status == CALSTORE_OK) EXPECT_TRUE(is_new);
    old_kept += is_old;
    new_kept += is_new;
    // And the store recovers: the next save works and wins.
    ASSERT_EQ(save(sim, calibration(3.0f)), CALSTORE_OK);
    ASSERT_EQ(load(sim, &record), CALSTORE_OK);
    ExpectSame(record.calibration, calibration(3.0f));
  }
  EXPECT_GT(old_kept, 0);
  EXPECT_GT(new_kept, 0);  // cuts after the write's last byte
}

// Writes `record` (CRC recomputed when asked) at the start of sector slot `slot`.
void put(SimFlash& sim, int slot, CalstoreRecord record, bool fix_crc = true) {
  if (fix_crc) record.crc = calstore_crc32(&record, offsetof(CalstoreRecord, crc));
  std::vector<uint8_t>& bytes = sim.sector(kDefaultCalstoreLayout.sector[slot]);
  std::memcpy(bytes.data(), &record, sizeof record);
}

CalstoreRecord good_record(uint32_t sequence) {
  CalstoreRecord r{};
  r.magic = CALSTORE_MAGIC;
  r.version = CALSTORE_VERSION;
  r.length = offsetof(CalstoreRecord, crc);
  r.sequence = sequence;
  r.calibration = calibration(1.0f);
  return r;
}

// A rotation about z by 0.1 rad, in float.
void set_alignment(FirmwareCalibration* c) {
  const float s = std::sin(0.1f), k = std::cos(0.1f);
  const float r[3][3] = {{k, -s, 0.0f}, {s, k, 0.0f}, {0.0f, 0.0f, 1.0f}};
  c->aligned = 1u;
  std::memcpy(c->alignment, r, sizeof r);
}

TEST(Calstore, AnAlignedCalibrationComesBack) {
  SimFlash sim;
  FirmwareCalibration aligned = calibration(1.0f);
  set_alignment(&aligned);
  ASSERT_EQ(save(sim, aligned), CALSTORE_OK);
  CalstoreRecord record;
  ASSERT_EQ(load(sim, &record), CALSTORE_OK);
  EXPECT_EQ(record.version, CALSTORE_VERSION);
  ExpectSame(record.calibration, aligned);
  FirmwareCalibration reflected = aligned;
  reflected.alignment[2][2] = -1.0f;
  EXPECT_EQ(save(sim, reflected), CALSTORE_INVALID);
}

// The bytes a firmware before the alignment wrote (version 1, 76 bytes under the CRC):
// they load as that calibration with aligned = 0, and the next save writes version 2
// beside them and wins.
TEST(Calstore, AVersion1RecordStillLoads) {
  SimFlash sim;
  const FirmwareCalibration c = calibration(1.0f);
  uint8_t v1[80];
  const uint32_t magic = CALSTORE_MAGIC, sequence = 41, samples = 2900;
  const uint16_t version = 1, length = 76;
  const float heading = 0.07f, coverage = 0.91f;
  std::memcpy(v1 + 0, &magic, 4);
  std::memcpy(v1 + 4, &version, 2);
  std::memcpy(v1 + 6, &length, 2);
  std::memcpy(v1 + 8, &sequence, 4);
  std::memcpy(v1 + 12, c.offset, 12);
  std::memcpy(v1 + 24, c.soft_iron, 36);
  std::memcpy(v1 + 60, &c.field_strength, 4);
  std::memcpy(v1 + 64, &heading, 4);
  std::memcpy(v1 + 68, &coverage, 4);
  std::memcpy(v1 + 72, &samples, 4);
  const uint32_t crc = calstore_crc32(v1, 76);
  std::memcpy(v1 + 76, &crc, 4);
  std::vector<uint8_t>& bytes = sim.sector(kDefaultCalstoreLayout.sector[0]);
  std::memcpy(bytes.data(), v1, sizeof v1);
  CalstoreRecord record;
  ASSERT_EQ(load(sim, &record), CALSTORE_OK);
  ExpectSame(record.calibration, c);  // aligned = 0, as the on-device fit leaves it
  EXPECT_EQ(record.sequence, 41u);
  EXPECT_EQ(record.samples, 2900u);
  EXPECT_EQ(record.predicted_heading_error_deg, heading);
  EXPECT_EQ(record.coverage, coverage);
  // A torn version 1 record is torn, not old.
  bytes[30] ^= 0x01;
  EXPECT_EQ(load(sim, &record), CALSTORE_TORN);
  bytes[30] ^= 0x01;
  ASSERT_EQ(save(sim, calibration(2.0f)), CALSTORE_OK);
  ASSERT_EQ(load(sim, &record), CALSTORE_OK);
  EXPECT_EQ(record.version, CALSTORE_VERSION);
  EXPECT_EQ(record.sequence, 42u);
  ExpectSame(record.calibration, calibration(2.0f));
}

TEST(Calstore, TornOldAndInvalidRecordsAreNoCalibration) {
  CalstoreRecord record;
  {
    SimFlash sim;  // garbage, as after a cut mid-erase
    std::mt19937 random(3);
    for (uint8_t& b : sim.sector(kDefaultCalstoreLayout.sector[0]))
      b = static_cast<uint8_t>(random());
    EXPECT_EQ(load(sim, &record), CALSTORE_TORN);
  }
  {
    SimFlash sim;  // one flipped bit in a record
    CalstoreRecord r = good_record(1);
    r.crc = calstore_crc32(&r, offsetof(CalstoreRecord, crc));
    r.calibration.offset[1] = -r.calibration.offset[1];
    put(sim, 0, r, false);
    EXPECT_EQ(load(sim, &record), CALSTORE_TORN);
  }
  {
    SimFlash sim;  // a future layout
    CalstoreRecord r = good_record(1);
    r.version = 3;
    put(sim, 1, r);
    EXPECT_EQ(load(sim, &record), CALSTORE_OLD_VERSION);
  }
  for (int bad = 0; bad < 7; ++bad) {
    SimFlash sim;  // a CRC that holds over numbers that are not a calibration
    CalstoreRecord r = good_record(1);
    if (bad == 0) r.calibration.offset[0] = std::numeric_limits<float>::quiet_NaN();
    if (bad == 1) r.calibration.field_strength = 0.0f;
    if (bad == 2) r.calibration.soft_iron[0][1] = 0.5f;   // not symmetric
    if (bad == 3) r.calibration.soft_iron[2][2] = -1.0f;  // not positive definite
    if (bad == 4) r.calibration.aligned = 2u;             // neither 0 nor 1
    if (bad >= 5) r.calibration.aligned = 1u;
    if (bad == 5) r.calibration.alignment[2][2] = -1.0f;  // a reflection
    if (bad == 6) r.calibration.alignment[0][1] = 0.01f;  // not orthonormal
    put(sim, 0, r);
    EXPECT_EQ(load(sim, &record), CALSTORE_INVALID) << bad;
  }
  {
    SimFlash sim;  // a torn record next to a good one: the good one is used
    put(sim, 0, good_record(7));
    CalstoreRecord torn = good_record(8);
    put(sim, 1, torn, false);
    ASSERT_EQ(load(sim, &record), CALSTORE_OK);
    EXPECT_EQ(record.sequence, 7u);
  }
  {
    SimFlash sim;  // sequence numbers wrap
    put(sim, 0, good_record(0xFFFFFFFFu));
    put(sim, 1, good_record(0u));
    ASSERT_EQ(load(sim, &record), CALSTORE_OK);
    EXPECT_EQ(record.sequence, 0u);
  }
}

TEST(Calstore, ClearErasesBothSectors) {
  SimFlash sim;
  ASSERT_EQ(save(sim, calibration(1.0f)), CALSTORE_OK);
  ASSERT_EQ(save(sim, calibration(2.0f)), CALSTORE_OK);
  EXPECT_EQ(calstore_clear(sim.flash(), &kDefaultCalstoreLayout, nullptr), CALSTORE_OK);
  CalstoreRecord record;
  EXPECT_EQ(load(sim, &record), CALSTORE_EMPTY);
  ASSERT_EQ(save(sim, calibration(3.0f)), CALSTORE_OK);
  ASSERT_EQ(load(sim, &record), CALSTORE_OK);
  EXPECT_EQ(record.sequence, 1u);
}

TEST(Calstore, FlashFailuresAreReportedAndKeepTheOldCalibration) {
  SimFlash sim;
  ASSERT_EQ(save(sim, calibration(1.0f)), CALSTORE_OK);
  int status = 0;
  sim.next_erase_status = IAP_BUSY;
  EXPECT_EQ(save(sim, calibration(2.0f), &status), CALSTORE_FLASH_ERROR);
  EXPECT_EQ(status, IAP_BUSY);
  sim.next_program_status = IAP_SECTOR_NOT_PREPARED;
  EXPECT_EQ(save(sim, calibration(2.0f), &status), CALSTORE_FLASH_ERROR);
  EXPECT_EQ(status, IAP_SECTOR_NOT_PREPARED);
  sim.drop_bits = true;
  EXPECT_EQ(save(sim, calibration(2.0f)), CALSTORE_VERIFY_FAILED);
  CalstoreRecord record;
  ASSERT_EQ(load(sim, &record), CALSTORE_OK);
  ExpectSame(record.calibration, calibration(1.0f));
  sim.next_erase_status = IAP_BUSY;
  EXPECT_EQ(calstore_clear(sim.flash(), &kDefaultCalstoreLayout, &status),
            CALSTORE_FLASH_ERROR);
}

TEST(Calstore, AnInvalidCalibrationIsNeverWritten) {
  SimFlash sim;
  FirmwareCalibration bad = calibration(1.0f);
  bad.soft_iron[1][1] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(save(sim, bad), CALSTORE_INVALID);
  EXPECT_EQ(sim.erases(), 0);
}

}  // namespace
}  // namespace magcal::firmware_test
