#include <gtest/gtest.h>

#include <vector>

#include "pca9685.h"

namespace {
struct transaction {
  uint8_t address;
  std::vector<uint8_t> bytes;
};
std::vector<transaction> transactions;
std::vector<uint16_t> waits;
int fail_at = -1;  // index of the transaction that times out

uint8_t fake_write(uint8_t address, const uint8_t *bytes, uint8_t length) {
  int index = (int)transactions.size();
  transactions.push_back({address, std::vector<uint8_t>(bytes, bytes + length)});
  return index == fail_at ? 5 : 0;
}
void fake_wait(uint16_t us) { waits.push_back(us); }
const pca_bus bus = {fake_write, fake_wait};

class Pca : public ::testing::Test {
 protected:
  void SetUp() override {
    transactions.clear();
    waits.clear();
    fail_at = -1;
  }
};
}  // namespace

TEST_F(Pca, InitSleepsSetsPrescaleWakesAndRestarts) {
  ASSERT_EQ(pca_init(&bus, 0x41, PCA_PRESCALE_50HZ), 0);
  std::vector<std::vector<uint8_t>> expected = {
      {0x00, 0x30}, {0xFE, 121}, {0x01, 0x04}, {0x00, 0x20}, {0x00, 0xA0}};
  ASSERT_EQ(transactions.size(), expected.size());
  for (size_t i = 0; i < expected.size(); i++) {
    EXPECT_EQ(transactions[i].address, 0x41);
    EXPECT_EQ(transactions[i].bytes, expected[i]) << i;
  }
  ASSERT_EQ(waits.size(), 1u);
  EXPECT_GE(waits[0], 500);
}

TEST_F(Pca, InitStopsAtTheFirstFailure) {
  fail_at = 1;
  EXPECT_EQ(pca_init(&bus, 0x40, PCA_PRESCALE_50HZ), 5);
  EXPECT_EQ(transactions.size(), 2u);
}

TEST_F(Pca, CountsUseThePrescalesRealPeriod) {
  // 122 / 25 MHz = 4.88 µs per count.
  EXPECT_EQ(pca_counts_from_us(1500, 121), 307);  // 307.38
  EXPECT_EQ(pca_counts_from_us(500, 121), 102);   // 102.46
  EXPECT_EQ(pca_counts_from_us(2500, 121), 512);  // 512.30
  EXPECT_EQ(pca_counts_from_us(0, 121), 0);
  EXPECT_EQ(pca_counts_from_us(60000, 121), 4095);
  EXPECT_EQ(pca_counts_from_us(1000, 3), 4095);
}

TEST_F(Pca, ChannelWriteIsOneAutoIncrementTransaction) {
  ASSERT_EQ(pca_write_counts(&bus, 0x40, 3, 307), 0);
  ASSERT_EQ(transactions.size(), 1u);
  EXPECT_EQ(transactions[0].bytes, (std::vector<uint8_t>{0x06 + 12, 0, 0, 307 & 0xFF, 307 >> 8}));
  ASSERT_EQ(pca_write_counts(&bus, 0x40, 15, 5000), 0);
  EXPECT_EQ(transactions[1].bytes, (std::vector<uint8_t>{0x06 + 60, 0, 0, 0xFF, 0x0F}));
  EXPECT_NE(pca_write_counts(&bus, 0x40, 16, 300), 0);
  EXPECT_EQ(transactions.size(), 2u);
  fail_at = 2;
  EXPECT_EQ(pca_write_counts(&bus, 0x40, 0, 300), 5);
}
