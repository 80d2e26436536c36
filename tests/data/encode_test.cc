// EncodeFullChunks, the workers' encoder of HDF5 chunks: every block it makes must be a zlib
// stream that inflates to the bytes of HDF5's shuffle filter applied to the (padded) rows, whatever
// the data; compressible data must come out smaller. The file round trip through HDF5's own
// filters is in trajectory_file_test.cc.

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/data/trajectory_file.h"
#include "zlib_block.h"

namespace homeo::data {
namespace {

std::vector<unsigned char> Shuffled(const std::vector<double>& d) {
  const std::size_t n = d.size();
  std::vector<unsigned char> out(n * 8);
  const auto* src = reinterpret_cast<const unsigned char*>(d.data());
  for (std::size_t k = 0; k < 8; ++k)
    for (std::size_t e = 0; e < n; ++e) out[k * n + e] = src[e * 8 + k];
  return out;
}

std::vector<unsigned char> Inflated(const std::vector<unsigned char>& z, std::size_t size) {
  std::vector<unsigned char> out(size + 16);
  uLongf len = static_cast<uLongf>(out.size());
  const int rc = uncompress(out.data(), &len, z.data(), static_cast<uLong>(z.size()));
  EXPECT_EQ(rc, Z_OK) << "zlib rejected the stream";
  out.resize(rc == Z_OK ? len : 0);
  return out;
}

/// Encodes `rows` rows of `columns` columns (a chunk of `chunk_rows`) and checks the block.
/// Returns its size over the raw size of a full chunk.
double Check(const std::vector<double>& data, int columns, int chunk_rows, const std::string& what) {
  SCOPED_TRACE(what);
  std::vector<SeriesSpec> series = {{"s", 0, columns, "", {}, chunk_rows}};
  TrajectoryChunk chunk;
  chunk.data = {data};
  EncodeFullChunks(chunk, series, true);
  EXPECT_EQ(chunk.encoded.size(), 1u);
  const EncodedBlock& e = chunk.encoded.at(0);
  EXPECT_EQ(e.rows, data.size() / static_cast<std::size_t>(columns));
  EXPECT_TRUE(chunk.data[0].empty()) << "an encoded series travels encoded only";
  std::vector<double> padded = data;
  padded.resize(static_cast<std::size_t>(chunk_rows) * static_cast<std::size_t>(columns), 0.0);
  const std::vector<unsigned char> want = Shuffled(padded);
  const std::vector<unsigned char> got = Inflated(e.bytes, want.size());
  EXPECT_EQ(got.size(), want.size());
  EXPECT_TRUE(got == want) << "inflated bytes differ from the shuffled rows";
  return static_cast<double>(e.bytes.size()) / static_cast<double>(want.size());
}

TEST(EncodeFullChunks, BlocksInflateToTheShuffledRowsWhateverTheData) {
  Rng rng(11);
  const int rows = 4096;
  std::vector<double> smooth, noisy, constant, zeros, signs, special, steps;
  for (int i = 0; i < rows * 3; ++i) {
    smooth.push_back(std::sin(i * 1e-3) * 0.7);
    noisy.push_back(rng.Uniform(-1.0, 1.0));
    constant.push_back(0.25);
    zeros.push_back(0.0);
    signs.push_back(i % 2 ? -1e-3 * i : 1e3 / (i + 1));
    special.push_back(i % 5 == 0   ? std::numeric_limits<double>::quiet_NaN()
                      : i % 5 == 1 ? std::numeric_limits<double>::infinity()
                      : i % 5 == 2 ? -std::numeric_limits<double>::denorm_min()
                                   : rng.Uniform(-1e300, 1e300));
    steps.push_back(std::floor(i / 700.0));
  }
  Check(smooth, 3, rows, "smooth");
  Check(noisy, 3, rows, "noisy");
  Check(constant, 3, rows, "constant");
  Check(zeros, 3, rows, "zeros");
  Check(signs, 3, rows, "alternating signs and magnitudes");
  Check(special, 3, rows, "NaN, inf, denormals, huge");
  Check(steps, 3, rows, "steps");
}

TEST(EncodeFullChunks, ShortAndWideChunksAndTheLastPartialOne) {
  Rng rng(5);
  std::vector<double> one = {0.5};
  Check(one, 1, 1, "one value");
  std::vector<double> seven;  // 7 elements: fewer than one 8-element transpose
  for (int i = 0; i < 7; ++i) seven.push_back(rng.Uniform(-2.0, 2.0));
  Check(seven, 7, 1, "one row of 7");
  std::vector<double> wide;  // 4096 × 9: the low planes span several 64 KiB stored blocks
  for (int i = 0; i < 4096 * 9; ++i) wide.push_back(rng.Uniform(-1.0, 1.0) * (1 + i % 9));
  Check(wide, 9, 4096, "4096 x 9");
  std::vector<double> partial(wide.begin(), wide.begin() + 1001 * 9);  // a trial's last chunk
  Check(partial, 9, 4096, "1001 of 4096 rows");
  std::vector<double> odd(wide.begin(), wide.begin() + 13 * 3);
  Check(odd, 3, 4095, "13 of 4095 rows");
}

TEST(EncodeFullChunks, SkewedBytesThatNeedLengthLimitedCodes) {
  // The top byte plane takes value k with a Fibonacci frequency, interleaved so that no runs form:
  // an optimal Huffman code for it is deeper than deflate's 15 bits.
  std::vector<std::uint64_t> fib = {1, 1};
  while (fib.size() < 22) fib.push_back(fib[fib.size() - 1] + fib[fib.size() - 2]);
  std::vector<double> d;
  std::vector<std::uint64_t> left = fib;
  for (bool any = true; any;) {
    any = false;
    for (std::size_t k = 0; k < left.size(); ++k) {
      if (left[k] == 0) continue;
      --left[k];
      any = true;
      const std::uint64_t bits = (static_cast<std::uint64_t>(0x10 + k) << 56) | (0x0123456789ABull + d.size());
      double v;
      std::memcpy(&v, &bits, sizeof v);
      d.push_back(v);
    }
  }
  Check(d, 1, static_cast<int>(d.size()), "Fibonacci-distributed top bytes");
}

TEST(EncodeFullChunks, CompressibleRowsComeOutSmaller) {
  // A time column and slowly varying signals: their sign/exponent planes are nearly constant.
  std::vector<double> t, slow;
  for (int i = 0; i < 4096; ++i) {
    t.push_back(i * 0.01);
    slow.push_back(0.3 + 0.1 * std::sin(i * 1e-3));
  }
  EXPECT_LT(Check(t, 1, 4096, "time"), 0.80);
  EXPECT_LT(Check(slow, 1, 4096, "slow signal"), 0.78);
  // Noise in its mantissa bits: the six stored planes bound it below by 0.75, and the block may
  // not grow beyond its stored size (plus a few framing bytes).
  Rng rng(3);
  std::vector<double> noisy;
  for (int i = 0; i < 4096; ++i) noisy.push_back(rng.Uniform(-1.0, 1.0));
  const double r = Check(noisy, 1, 4096, "noise");
  EXPECT_GT(r, 0.75);
  EXPECT_LT(r, 1.01);
}

TEST(EncodePieces, ShuffleMatchesThePlainShuffleAtEveryLength) {
  Rng rng(11);
  for (std::size_t n : std::vector<std::size_t>{0u, 1u, 7u, 8u, 9u, 15u, 16u, 17u, 31u, 32u, 33u, 100u, 4096u, 4099u}) {
    std::vector<double> d(n);
    for (auto& v : d) v = rng.Normal() * 1e3;
    std::vector<unsigned char> got(n * 8 + 1, 0xAB);
    detail::ShuffleDoubles(d.data(), n, got.data());
    EXPECT_EQ(got[n * 8], 0xAB) << "wrote past the planes, n = " << n;
    got.resize(n * 8);
    EXPECT_TRUE(got == Shuffled(d)) << "n = " << n;
  }
}

TEST(EncodePieces, Adler32EqualsZlibsOnEveryKindOfInput) {
  Rng rng(12);
  std::vector<unsigned char> bytes(200000);
  for (auto& b : bytes) b = static_cast<unsigned char>(rng.Uniform(0.0, 256.0));
  std::vector<unsigned char> ones(200000, 0xFF);  // the largest sums (the reduction's bound)
  for (const std::vector<unsigned char>* src : {&bytes, &ones})
    for (std::size_t n :
         std::vector<std::size_t>{0u, 1u, 15u, 16u, 17u, 5551u, 5552u, 5553u, 5552u * 3 + 7, 65536u, 200000u}) {
      const auto want = static_cast<std::uint32_t>(adler32_z(1, src->data(), n));
      EXPECT_EQ(detail::Adler32(1, src->data(), n), want) << "n = " << n;
      // Continued from a checksum other than 1, starting at an unaligned byte.
      if (n > 3) {
        const auto head = static_cast<std::uint32_t>(adler32_z(1, src->data(), 3));
        EXPECT_EQ(detail::Adler32(head, src->data() + 3, n - 3), want) << "continued, n = " << n;
      }
    }
}

}  // namespace
}  // namespace homeo::data
