#include "zlib_block.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>

namespace homeo::data::detail {
namespace {

static_assert(std::endian::native == std::endian::little, "the shuffle below assumes little-endian doubles");

constexpr std::size_t kStoredMax = 65535;  // bytes per stored block (RFC 1951 3.2.4)

/// `code` of `len` bits, reversed: Huffman codes are sent most significant bit first into a
/// stream packed from the least significant bit (RFC 1951 3.1.1).
constexpr std::uint32_t Reverse(std::uint32_t code, int len) {
  std::uint32_t r = 0;
  for (int i = 0; i < len; ++i) r |= ((code >> i) & 1u) << (len - 1 - i);
  return r;
}

struct Code {
  std::uint32_t bits = 0;
  int len = 0;
};

/// Appends `bits` (least significant first) to a byte buffer; at most 56 bits per call. Every
/// call stores eight bytes at the write position, so the buffer needs 8 bytes of room past the
/// end of what is written.
class BitWriter {
 public:
  explicit BitWriter(unsigned char* p) : p_(p) {}
  void Put(std::uint64_t bits, int len) {
    acc_ |= bits << n_;
    n_ += len;                            // at most 7 + 56 = 63
    std::memcpy(p_, &acc_, sizeof acc_);  // little-endian host (asserted above)
    const int whole = n_ & ~7;
    p_ += whole >> 3;
    acc_ >>= whole;
    n_ &= 7;
  }
  /// Writes the partial last byte; returns the end of the written bytes.
  unsigned char* Finish() {
    if (n_ > 0) *p_++ = static_cast<unsigned char>(acc_ & 0xFFu);
    acc_ = 0;
    n_ = 0;
    return p_;
  }

 private:
  unsigned char* p_;
  std::uint64_t acc_ = 0;
  int n_ = 0;
};

/// Stored blocks of `bytes[0..n)` at `p`; the last one final if `final_block`. Returns the end.
unsigned char* Stored(const unsigned char* bytes, std::size_t n, bool final_block, unsigned char* p) {
  do {
    const std::size_t len = std::min(n, kStoredMax);
    n -= len;
    *p++ = (final_block && n == 0) ? 1 : 0;  // BFINAL, BTYPE = 00, padding to the byte boundary
    p[0] = static_cast<unsigned char>(len & 0xFFu);
    p[1] = static_cast<unsigned char>(len >> 8);
    p[2] = static_cast<unsigned char>(~len & 0xFFu);
    p[3] = static_cast<unsigned char>((~len >> 8) & 0xFFu);
    p += 4;
    std::memcpy(p, bytes, len);
    p += len;
    bytes += len;
  } while (n > 0);
  return p;
}

std::size_t StoredSize(std::size_t n) { return n + 5 * std::max<std::size_t>(1, (n + kStoredMax - 1) / kStoredMax); }

/// Huffman code lengths (at most `limit` bits) for `freq`; symbols of frequency 0 get length 0.
/// At least two symbols must have a non-zero frequency, so that the code is complete (zlib's
/// inflater rejects incomplete codes). Where the optimal tree is deeper than `limit`, the
/// frequencies are halved (keeping every used symbol at least 1) until it is not: rare, and only
/// a little less than optimal.
void CodeLengths(std::vector<std::uint32_t> freq, int limit, std::vector<int>& len) {
  const std::size_t n = freq.size();
  len.assign(n, 0);
  std::vector<std::uint64_t> weight;
  std::vector<int> parent;
  for (;;) {
    // Nodes 0..n-1 are the symbols; internal nodes follow. Two sorted queues (leaves by weight,
    // internal nodes in creation order, which is also by weight) build the tree in O(n log n).
    std::vector<int> leaves;
    for (std::size_t s = 0; s < n; ++s)
      if (freq[s] > 0) leaves.push_back(static_cast<int>(s));
    std::stable_sort(leaves.begin(), leaves.end(), [&](int a, int b) {
      return freq[static_cast<std::size_t>(a)] < freq[static_cast<std::size_t>(b)];
    });
    weight.assign(n, 0);
    for (std::size_t s = 0; s < n; ++s) weight[s] = freq[s];
    parent.assign(n, -1);
    std::size_t li = 0, ii = n;
    auto take = [&]() {
      const bool leaf =
          li < leaves.size() && (ii >= weight.size() || weight[static_cast<std::size_t>(leaves[li])] <= weight[ii]);
      return leaf ? leaves[li++] : static_cast<int>(ii++);
    };
    for (std::size_t k = 1; k < leaves.size(); ++k) {
      const int a = take(), b = take();
      weight.push_back(weight[static_cast<std::size_t>(a)] + weight[static_cast<std::size_t>(b)]);
      parent.push_back(-1);
      parent[static_cast<std::size_t>(a)] = parent[static_cast<std::size_t>(b)] = static_cast<int>(weight.size() - 1);
    }
    // Depths: parents come after their children, so walk the nodes from the root down.
    std::vector<int> depth(weight.size(), 0);
    for (std::size_t k = weight.size(); k-- > 0;)
      if (parent[k] >= 0) depth[k] = depth[static_cast<std::size_t>(parent[k])] + 1;
    int deepest = 0;
    for (std::size_t s = 0; s < n; ++s) {
      len[s] = freq[s] > 0 ? depth[s] : 0;
      deepest = std::max(deepest, len[s]);
    }
    if (deepest <= limit) return;
    for (auto& f : freq)
      if (f > 0) f = std::max<std::uint32_t>(1, f / 2);
  }
}

/// Canonical Huffman codes (RFC 1951 3.2.2) for `len`, bit-reversed for the stream.
void CanonicalCodes(const std::vector<int>& len, std::vector<Code>& codes) {
  int count[16] = {0};
  for (int l : len) ++count[l];
  count[0] = 0;
  std::uint32_t next[16] = {0}, code = 0;
  for (int bits = 1; bits < 16; ++bits) {
    code = (code + static_cast<std::uint32_t>(count[bits - 1])) << 1;
    next[bits] = code;
  }
  codes.assign(len.size(), Code{});
  for (std::size_t s = 0; s < len.size(); ++s)
    if (len[s] > 0) codes[s] = {Reverse(next[len[s]]++, len[s]), len[s]};
}

/// Lengths 3..258 as (length symbol − 257, extra bits, base).
struct LengthCode {
  int index = 0, extra = 0, base = 0;
};
struct LengthTable {
  std::array<LengthCode, 259> of{};
};
constexpr LengthTable MakeLengthTable() {
  constexpr int base[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                            31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
  constexpr int extra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
  LengthTable t;
  for (int length = 3; length <= 258; ++length) {
    int k = 28;
    while (base[k] > length) --k;
    t.of[static_cast<std::size_t>(length)] = {k, extra[k], base[k]};
  }
  return t;
}
constexpr LengthTable kLengths = MakeLengthTable();
LengthCode LengthOf(int length) { return kLengths.of[static_cast<std::size_t>(length)]; }

/// The end of the run of `b` that starts at bytes[i] (bytes[i] == b): the first j > i with
/// bytes[j] != b, or n. Past the first byte, eight bytes per comparison.
std::size_t RunEnd(const unsigned char* bytes, std::size_t i, std::size_t n, unsigned char b) {
  std::size_t j = i + 1;
  if (j >= n || bytes[j] != b) return j;  // the common case in a changing plane: no run
  const std::uint64_t pattern = 0x0101010101010101ull * b;
  for (; j + 8 <= n; j += 8) {
    std::uint64_t w;
    std::memcpy(&w, bytes + j, sizeof w);
    if (const std::uint64_t d = w ^ pattern; d != 0)
      return j + static_cast<std::size_t>(std::countr_zero(d)) / 8;  // little-endian (asserted)
  }
  while (j < n && bytes[j] == b) ++j;
  return j;
}

/// One final dynamic-Huffman block (RFC 1951 3.2.7) of `bytes[0..n)`, n > 0: literals, and each
/// run of a repeated byte as matches at distance 1 (the only distance code). Returns the end.
unsigned char* DynamicRuns(const unsigned char* bytes, std::size_t n, std::vector<std::uint16_t>& tokens,
                           unsigned char* p) {
  // Tokens: 0..255 a literal, 256 + L a match of length L (3..258) at distance 1. At most one
  // token per byte; the buffer only grows.
  if (tokens.size() < n) tokens.resize(n);
  std::uint16_t* tok = tokens.data();
  // Every byte counted as a literal first, in four tables (no chain of increments of one
  // counter through memory); the bytes that matches cover are taken off below.
  std::vector<std::uint32_t> freq(286, 0);
  {
    std::uint32_t count[4][256] = {};
    std::size_t k = 0;
    for (; k + 4 <= n; k += 4) {
      ++count[0][bytes[k]];
      ++count[1][bytes[k + 1]];
      ++count[2][bytes[k + 2]];
      ++count[3][bytes[k + 3]];
    }
    for (; k < n; ++k) ++count[0][bytes[k]];
    for (std::size_t c = 0; c < 256; ++c) freq[c] = count[0][c] + count[1][c] + count[2][c] + count[3][c];
  }
  std::size_t i = 0;
  while (i < n) {
    const unsigned char b = bytes[i];
    *tok++ = b;
    const std::size_t j = RunEnd(bytes, i, n, b);
    std::size_t run = j - i - 1;
    if (run >= 3) {
      std::size_t covered = 0;
      while (run >= 3) {
        const auto len = static_cast<int>(std::min<std::size_t>(run, 258));
        *tok++ = static_cast<std::uint16_t>(256 + len);
        ++freq[static_cast<std::size_t>(257 + LengthOf(len).index)];
        run -= static_cast<std::size_t>(len);
        covered += static_cast<std::size_t>(len);
      }
      freq[b] -= static_cast<std::uint32_t>(covered);
    }
    for (; run > 0; --run) *tok++ = b;
    i = j;
  }
  const std::size_t ntokens = static_cast<std::size_t>(tok - tokens.data());
  freq[256] = 1;  // end of block
  std::vector<int> lit_len;
  CodeLengths(freq, 15, lit_len);
  std::vector<Code> lit;
  CanonicalCodes(lit_len, lit);
  int hlit = 286;
  while (hlit > 257 && lit_len[static_cast<std::size_t>(hlit - 1)] == 0) --hlit;

  // The code lengths (lit/len, then the one distance code of length 1), run-length coded with
  // the code-length alphabet: 16 = repeat the previous 3-6 times, 17/18 = 3-10/11-138 zeros.
  std::vector<int> lengths(lit_len.begin(), lit_len.begin() + hlit);
  lengths.push_back(1);
  struct ClToken {
    int sym, extra_bits, extra;
  };
  std::vector<ClToken> cl_tokens;
  std::vector<std::uint32_t> cl_freq(19, 0);
  for (std::size_t k = 0; k < lengths.size();) {
    const int l = lengths[k];
    std::size_t r = 1;
    while (k + r < lengths.size() && lengths[k + r] == l) ++r;
    std::size_t left = r;
    if (l == 0) {
      while (left >= 11) {
        const std::size_t c = std::min<std::size_t>(left, 138);
        cl_tokens.push_back({18, 7, static_cast<int>(c - 11)});
        left -= c;
      }
      if (left >= 3) {
        cl_tokens.push_back({17, 3, static_cast<int>(left - 3)});
        left = 0;
      }
    } else {
      cl_tokens.push_back({l, 0, 0});
      --left;
      while (left >= 3) {
        const std::size_t c = std::min<std::size_t>(left, 6);
        cl_tokens.push_back({16, 2, static_cast<int>(c - 3)});
        left -= c;
      }
    }
    for (; left > 0; --left) cl_tokens.push_back({l, 0, 0});
    k += r;
  }
  for (const auto& t : cl_tokens) ++cl_freq[static_cast<std::size_t>(t.sym)];
  int used = 0;
  for (auto f : cl_freq) used += f > 0 ? 1 : 0;
  if (used < 2) cl_freq[cl_freq[0] > 0 ? 1 : 0] = 1;  // a complete code needs two symbols
  std::vector<int> cl_len;
  CodeLengths(cl_freq, 7, cl_len);
  std::vector<Code> cl;
  CanonicalCodes(cl_len, cl);
  constexpr int kOrder[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
  int hclen = 19;
  while (hclen > 4 && cl_len[static_cast<std::size_t>(kOrder[hclen - 1])] == 0) --hclen;

  BitWriter w(p);
  w.Put(0b101, 3);  // BFINAL = 1, BTYPE = 10 (dynamic Huffman codes)
  w.Put(static_cast<std::uint32_t>(hlit - 257), 5);
  w.Put(0, 5);  // HDIST: one distance code
  w.Put(static_cast<std::uint32_t>(hclen - 4), 4);
  for (int k = 0; k < hclen; ++k) w.Put(static_cast<std::uint32_t>(cl_len[static_cast<std::size_t>(kOrder[k])]), 3);
  for (const auto& t : cl_tokens) {
    const Code& c = cl[static_cast<std::size_t>(t.sym)];
    w.Put(c.bits, c.len);
    if (t.extra_bits > 0) w.Put(static_cast<std::uint32_t>(t.extra), t.extra_bits);
  }
  // One code per token: a literal's, or a match's length symbol with its extra bits and then the
  // distance code "0" (one bit: distance 1).
  std::array<Code, 256 + 259> code{};
  for (int c = 0; c < 256; ++c) code[static_cast<std::size_t>(c)] = lit[static_cast<std::size_t>(c)];
  for (int len = 3; len <= 258; ++len) {
    const LengthCode lc = LengthOf(len);
    const Code& c = lit[static_cast<std::size_t>(257 + lc.index)];
    if (c.len == 0) continue;  // never used
    code[static_cast<std::size_t>(256 + len)] = {c.bits | (static_cast<std::uint32_t>(len - lc.base) << c.len),
                                                 c.len + lc.extra + 1};
  }
  // Two tokens per write (at most 2 × 21 bits): half as long a chain of dependent shifts.
  std::size_t k = 0;
  for (; k + 2 <= ntokens; k += 2) {
    const Code& a = code[tokens[k]];
    const Code& b = code[tokens[k + 1]];
    w.Put(a.bits | (static_cast<std::uint64_t>(b.bits) << a.len), a.len + b.len);
  }
  for (; k < ntokens; ++k) w.Put(code[tokens[k]].bits, code[tokens[k]].len);
  w.Put(lit[256].bits, lit[256].len);
  return w.Finish();
}

}  // namespace

void ShuffleDoubles(const double* values, std::size_t n, unsigned char* planes) {
  std::size_t e = 0;
#if defined(__SSE2__)
  // Sixteen elements (128 bytes, 8 registers) at a time, by four rounds of byte interleaves. Name
  // a byte by its element e = e3e2e1e0 and its byte k = k2k1k0: at the start, register
  // e3e2e1 holds it at position e0k2k1k0. An interleave of registers i and i | 2^b (low halves
  // into i, high halves into i | 2^b) moves each byte's position up one bit, bringing in the
  // register bit b at the bottom, and puts the position's old top bit into register bit b. With b =
  // 2, 1, 0, 2 the positions end as e3e2e1e0 and the register numbers as k0k2k1: one 16-byte
  // store per plane.
  const auto interleave = [](__m128i& a, __m128i& b) {
    const __m128i lo = _mm_unpacklo_epi8(a, b), hi = _mm_unpackhi_epi8(a, b);
    a = lo;
    b = hi;
  };
  for (; e + 16 <= n; e += 16) {
    const auto* in = reinterpret_cast<const __m128i*>(values + e);
    __m128i v0 = _mm_loadu_si128(in), v1 = _mm_loadu_si128(in + 1), v2 = _mm_loadu_si128(in + 2),
            v3 = _mm_loadu_si128(in + 3), v4 = _mm_loadu_si128(in + 4), v5 = _mm_loadu_si128(in + 5),
            v6 = _mm_loadu_si128(in + 6), v7 = _mm_loadu_si128(in + 7);
    // Named registers, not an array: the compiler keeps them all in registers.
    interleave(v0, v4), interleave(v1, v5), interleave(v2, v6), interleave(v3, v7);  // b = 2
    interleave(v0, v2), interleave(v1, v3), interleave(v4, v6), interleave(v5, v7);  // b = 1
    interleave(v0, v1), interleave(v2, v3), interleave(v4, v5), interleave(v6, v7);  // b = 0
    interleave(v0, v4), interleave(v1, v5), interleave(v2, v6), interleave(v3, v7);  // b = 2
    // Plane k is in register k0k2k1.
    const __m128i plane[8] = {v0, v4, v1, v5, v2, v6, v3, v7};
    for (std::size_t k = 0; k < 8; ++k) _mm_storeu_si128(reinterpret_cast<__m128i*>(planes + k * n + e), plane[k]);
  }
#endif
  // Eight elements at a time: a byte transpose of eight words, then one 8-byte store per plane.
  // (Single-byte stores to the eight planes, 4 KiB-multiples apart, alias in the cache.)
  for (; e + 8 <= n; e += 8) {
    std::uint64_t v[8];
    std::memcpy(v, values + e, sizeof v);
    // Transpose the 8×8 byte matrix (row j: element j's bytes) by swapping its off-diagonal
    // blocks of 4×4, then 2×2, then 1×1 bytes; afterwards word k holds byte k of each element.
    for (std::size_t j = 0; j < 4; ++j) {
      const std::uint64_t a = v[j], b = v[j + 4];
      v[j] = (a & 0x00000000FFFFFFFFull) | (b << 32);
      v[j + 4] = (a >> 32) | (b & 0xFFFFFFFF00000000ull);
    }
    for (std::size_t j : {0, 1, 4, 5}) {
      const std::uint64_t a = v[j], b = v[j + 2];
      v[j] = (a & 0x0000FFFF0000FFFFull) | ((b & 0x0000FFFF0000FFFFull) << 16);
      v[j + 2] = ((a >> 16) & 0x0000FFFF0000FFFFull) | (b & 0xFFFF0000FFFF0000ull);
    }
    for (std::size_t j : {0, 2, 4, 6}) {
      const std::uint64_t a = v[j], b = v[j + 1];
      v[j] = (a & 0x00FF00FF00FF00FFull) | ((b & 0x00FF00FF00FF00FFull) << 8);
      v[j + 1] = ((a >> 8) & 0x00FF00FF00FF00FFull) | (b & 0xFF00FF00FF00FF00ull);
    }
    for (std::size_t k = 0; k < 8; ++k) std::memcpy(planes + k * n + e, &v[k], sizeof v[k]);
  }
  for (; e < n; ++e) {
    std::uint64_t v;
    std::memcpy(&v, values + e, sizeof v);
    for (std::size_t k = 0; k < 8; ++k) planes[k * n + e] = static_cast<unsigned char>(v >> (8 * k));
  }
}

std::uint32_t Adler32(std::uint32_t adler, const unsigned char* bytes, std::size_t n) {
  constexpr std::uint32_t kBase = 65521;  // the largest prime below 2^16
  // Bytes per stretch between reductions: the most for which the sums cannot leave 32 bits
  // (RFC 1950's NMAX, 5552), rounded down to whole 16-byte blocks (it is one: 347 × 16).
  constexpr std::size_t kStretch = 5552;
  std::uint64_t s1 = adler & 0xFFFFu, s2 = adler >> 16;
  while (n > 0) {
    std::size_t len = std::min(n, kStretch);
    n -= len;
#if defined(__SSE2__)
    // Over a stretch of B blocks of 16 bytes: s1 grows by the sum of its bytes, and s2 by
    // 16·B·s1 (s1 as the stretch began), 16 times the sum over blocks of the bytes before each
    // block in the stretch, and each block's bytes weighted 16, 15, ..., 1.
    const std::size_t blocks = len / 16;
    if (blocks > 0) {
      const __m128i zero = _mm_setzero_si128();
      const __m128i w_first = _mm_setr_epi16(16, 15, 14, 13, 12, 11, 10, 9);
      const __m128i w_last = _mm_setr_epi16(8, 7, 6, 5, 4, 3, 2, 1);
      __m128i sum = zero, before = zero, weighted = zero;
      for (std::size_t b = 0; b < blocks; ++b) {
        const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(bytes + 16 * b));
        before = _mm_add_epi32(before, sum);
        sum = _mm_add_epi32(sum, _mm_sad_epu8(x, zero));  // two 64-bit lanes, each < 2^32 here
        weighted = _mm_add_epi32(weighted, _mm_madd_epi16(_mm_unpacklo_epi8(x, zero), w_first));
        weighted = _mm_add_epi32(weighted, _mm_madd_epi16(_mm_unpackhi_epi8(x, zero), w_last));
      }
      alignas(16) std::uint32_t a[4], p[4], w[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(a), sum);
      _mm_store_si128(reinterpret_cast<__m128i*>(p), before);
      _mm_store_si128(reinterpret_cast<__m128i*>(w), weighted);
      const std::uint64_t bytes_sum = std::uint64_t{a[0]} + a[2];
      const std::uint64_t before_sum = std::uint64_t{p[0]} + p[2];
      const std::uint64_t weighted_sum = std::uint64_t{w[0]} + w[1] + w[2] + w[3];
      s2 += 16 * blocks * s1 + 16 * before_sum + weighted_sum;
      s1 += bytes_sum;
      bytes += 16 * blocks;
      len -= 16 * blocks;
    }
#endif
    for (; len > 0; --len) {
      s1 += *bytes++;
      s2 += s1;
    }
    s1 %= kBase;
    s2 %= kBase;
  }
  return static_cast<std::uint32_t>((s2 << 16) | s1);
}

std::size_t EncodeShuffledDoubles(const double* values, std::size_t n, std::vector<unsigned char>& shuffled,
                                  std::vector<unsigned char>& out) {
  const std::size_t total = n * sizeof(double);
  if (shuffled.size() < total) shuffled.resize(total);
  unsigned char* planes = shuffled.data();
  ShuffleDoubles(values, n, planes);
  const std::size_t low = 6 * n, high = total - low;
  // Worst case: stored low planes, then the larger of the two encodings of the high planes (a
  // literal takes at most 15 bits, a match at most 21 for 3 or more bytes; the code-length
  // header at most 17 + 19·3 + 287·14 bits < 520 bytes), plus the zlib header and checksum.
  const std::size_t bound = 2 + StoredSize(low) + std::max(StoredSize(high), high * 15 / 8 + 1024) + 4;
  if (out.size() < bound) out.resize(bound);  // grown only: no zero-fill of kept space
  unsigned char* p = out.data();
  *p++ = 0x78;  // CMF: deflate, 32 KiB window
  *p++ = 0x01;  // FLG: no dictionary, check bits so that 0x7801 % 31 == 0
  thread_local std::vector<std::uint16_t> tokens;
  if (high == 0) {
    p = Stored(planes, low, true, p);  // also the empty stream's one empty block
  } else {
    p = Stored(planes, low, false, p);
    unsigned char* const top = p;
    p = DynamicRuns(planes + low, high, tokens, top);
    if (static_cast<std::size_t>(p - top) > StoredSize(high)) p = Stored(planes + low, high, true, top);
  }
  const std::uint32_t adler = Adler32(1, planes, total);
  *p++ = static_cast<unsigned char>(adler >> 24);
  *p++ = static_cast<unsigned char>(adler >> 16);
  *p++ = static_cast<unsigned char>(adler >> 8);
  *p++ = static_cast<unsigned char>(adler);
  return static_cast<std::size_t>(p - out.data());
}

}  // namespace homeo::data::detail
