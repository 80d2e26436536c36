// StateArchive (homeo/learners/state.h): the round trip of every visited type bit for bit (NaN
// payloads, −0), the generator with a pending Box-Muller spare, and the refusals: another shape,
// another layout, a truncated blob, bytes left over, no magic.

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/learners/state.h"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using homeo::Rng;
using homeo::learners::StateArchive;

namespace {

struct Thing {
  double d = 0;
  bool b = false;
  int i = 0;
  long l = 0;
  long long ll = 0;
  std::uint64_t u = 0;
  std::size_t z = 0;
  MatrixXd m = MatrixXd::Zero(2, 3);
  VectorXd v = VectorXd::Zero(4);
  VectorXd grows;  // resizable
  std::vector<double> list = std::vector<double>(3, 0.0);
  std::vector<bool> flags = std::vector<bool>(5, false);
  Rng rng{0};

  void VisitState(StateArchive& a) {
    a.Tag("thing");
    a(d);
    a(b);
    a(i);
    a(l);
    a(ll);
    a(u);
    a(z);
    a(m);
    a(v);
    a.Resizable(grows);
    a(list);
    a(flags);
    a(rng);
  }
};

bool SameBits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

std::string Save(Thing& t) {
  auto a = StateArchive::Saver();
  t.VisitState(a);
  return a.Blob();
}

void Load(Thing& t, std::string blob) {
  auto a = StateArchive::Loader(std::move(blob));
  t.VisitState(a);
  a.Done();
}

}  // namespace

TEST(StateArchive, EveryTypeRoundTripsBitForBit) {
  Thing t;
  t.d = std::bit_cast<double>(0x7FF8DEADBEEF1234ULL);  // a NaN with a payload
  t.b = true;
  t.i = -7;
  t.l = std::numeric_limits<long>::min();
  t.ll = 1234567890123LL;
  t.u = 0xFEDCBA9876543210ULL;
  t.z = 99;
  t.m << -0.0, 1e-310, -std::numeric_limits<double>::infinity(), 3, 4, 5;
  t.v << 1, 2, std::numeric_limits<double>::quiet_NaN(), -0.0;
  t.grows = VectorXd::LinSpaced(7, -1, 1);
  t.list = {-0.0, 0.5, std::numeric_limits<double>::denorm_min()};
  t.flags = {true, false, true, true, false};
  t.rng.Seed(17);
  t.rng.Next();
  const std::string blob = Save(t);

  Thing u;
  u.rng.Seed(99);
  Load(u, blob);
  EXPECT_TRUE(SameBits(u.d, t.d));
  EXPECT_EQ(u.b, t.b);
  EXPECT_EQ(u.i, t.i);
  EXPECT_EQ(u.l, t.l);
  EXPECT_EQ(u.ll, t.ll);
  EXPECT_EQ(u.u, t.u);
  EXPECT_EQ(u.z, t.z);
  for (Eigen::Index k = 0; k < t.m.size(); ++k) EXPECT_TRUE(SameBits(u.m.data()[k], t.m.data()[k])) << k;
  for (Eigen::Index k = 0; k < t.v.size(); ++k) EXPECT_TRUE(SameBits(u.v[k], t.v[k])) << k;
  ASSERT_EQ(u.grows.size(), 7);
  EXPECT_EQ(u.grows, t.grows);
  for (std::size_t k = 0; k < t.list.size(); ++k) EXPECT_TRUE(SameBits(u.list[k], t.list[k])) << k;
  EXPECT_EQ(u.flags, t.flags);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(u.rng.Next(), t.rng.Next());
  EXPECT_EQ(Save(u), Save(t)) << "saving the loaded object gives the same blob";
}

// The generator's state includes the spare normal of Box-Muller: a generator saved between the two
// normals of a pair gives the second one after loading, then the same stream.
TEST(StateArchive, RngRoundTripKeepsThePendingSpare) {
  Rng a(123);
  a.Normal();  // a spare is now pending
  auto s = StateArchive::Saver();
  s(a);
  const std::string blob = s.Blob();
  Rng b(456);
  auto l = StateArchive::Loader(blob);
  l(b);
  l.Done();
  for (int k = 0; k < 25; ++k) {
    const double x = a.Normal(), y = b.Normal();
    ASSERT_TRUE(SameBits(x, y)) << k;
    ASSERT_EQ(a.Next(), b.Next()) << k;  // odd counts of draws: the spare moves between pairs
  }
  // The first normal after loading is the spare: a fresh generator of the same seed gives another.
  Rng c(123);
  c.Normal();
  auto s2 = StateArchive::Saver();
  s2(c);
  Rng e(0);
  auto l2 = StateArchive::Loader(s2.Blob());
  l2(e);
  Rng f(123);
  EXPECT_FALSE(SameBits(e.Normal(), f.Normal()));
}

TEST(StateArchive, AnotherShapeIsRefusedWithBothShapes) {
  Thing t;
  const std::string blob = Save(t);
  Thing u;
  u.m = MatrixXd::Zero(3, 2);
  try {
    Load(u, blob);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("3x2"), std::string::npos) << what;
    EXPECT_NE(what.find("2x3"), std::string::npos) << what;
  }
  Thing w;
  w.v = VectorXd::Zero(5);
  EXPECT_THROW(Load(w, blob), std::runtime_error);
  Thing x;
  x.list.resize(4);
  EXPECT_THROW(Load(x, blob), std::runtime_error);
}

TEST(StateArchive, TruncatedLeftOverForeignAndMislaidBlobsAreRefused) {
  Thing t;
  t.grows = VectorXd::Ones(3);
  const std::string blob = Save(t);
  for (std::size_t n : {std::size_t{0}, std::size_t{5}, std::size_t{12}, blob.size() / 2, blob.size() - 1}) {
    Thing u;
    EXPECT_THROW(Load(u, blob.substr(0, n)), std::runtime_error) << n << " of " << blob.size() << " bytes";
  }
  Thing u;
  EXPECT_THROW(Load(u, blob + "x"), std::runtime_error) << "bytes left over";
  std::string bad = blob;
  bad[0] = 'X';
  EXPECT_THROW(Load(u, bad), std::runtime_error) << "no magic";
  bad = blob;
  bad[8] = 2;  // the version
  EXPECT_THROW(Load(u, bad), std::runtime_error) << "another version";

  // Another section name, and values in another order.
  auto a = StateArchive::Saver();
  a.Tag("other");
  EXPECT_THROW(Load(u, a.Blob()), std::runtime_error);
  auto b = StateArchive::Saver();
  b.Tag("thing");
  bool flag = true;
  b(flag);  // where a double is expected
  EXPECT_THROW(Load(u, b.Blob()), std::runtime_error);
  // An integer that does not fit the member it is loaded into.
  auto c = StateArchive::Saver();
  long long big = 1LL << 40;
  c(big);
  auto cl = StateArchive::Loader(c.Blob());
  int small = 0;
  EXPECT_THROW(cl(small), std::runtime_error);
}
