#pragma once
// The encoder of the workers' pre-compressed HDF5 chunks (docs/storage.md "Encoding on the
// workers"): the bytes of HDF5's shuffle filter followed by its deflate filter, written directly.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace homeo::data::detail {

/// Writes into `out[0..returned size)` one zlib stream (RFC 1950) of the HDF5-shuffled
/// bytes of `values[0..n)`: byte plane k of every little-endian double, for k = 0..7. The six
/// low-order planes (mantissa bits; they did not compress in the rows measured, docs/storage.md) go into stored blocks;
/// the two high-order planes (sign, exponent and the top mantissa bits) into one dynamic-Huffman block of literals and
/// runs (matches at distance 1), or stored blocks where that would be larger. `shuffled` and `out` are scratch space,
/// kept by the caller between calls: they only grow, so nothing is reallocated or zero-filled once they are large
/// enough.
std::size_t EncodeShuffledDoubles(const double* values, std::size_t n, std::vector<unsigned char>& shuffled,
                                  std::vector<unsigned char>& out);

/// HDF5's shuffle of `values[0..n)` into `planes[0..8n)`: byte k of element e goes to
/// planes[k·n + e] (little-endian doubles). SSE2 where the compiler targets it, else scalar.
void ShuffleDoubles(const double* values, std::size_t n, unsigned char* planes);

/// The Adler-32 checksum (RFC 1950 8.2) of `bytes[0..n)` continued from `adler` (1 for a new
/// stream): the same value as zlib's adler32_z, computed 16 bytes at a time with SSE2 where the
/// compiler targets it.
std::uint32_t Adler32(std::uint32_t adler, const unsigned char* bytes, std::size_t n);

}  // namespace homeo::data::detail
