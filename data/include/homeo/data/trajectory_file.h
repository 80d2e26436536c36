#pragma once
// One HDF5 file per trial (docs/storage.md): extendible, chunked, shuffle + deflate datasets
// of doubles, written as <path>.tmp, flushed, closed and renamed into place by Commit().

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace homeo::data {

/// A time series: one row per recorded step, `columns` doubles a row ("x": n columns).
/// A snapshot series: one `rows`×`columns` matrix per snapshot (3-D dataset K×rows×cols).
struct SeriesSpec {
  std::string name;  ///< dataset path, e.g. "x" or "controller/C"
  int rows = 0;      ///< 0 for a time series, >0 for a snapshot series
  int columns = 1;
  std::string unit;                       ///< attribute "unit"
  std::vector<std::string> column_names;  ///< attribute "columns" (comma separated), optional
  /// Rows (of a time series) or snapshots (of a snapshot series) per HDF5 chunk; 0: chosen by
  /// ChunkRows. A producer that sends exactly this many per TrajectoryChunk can encode them
  /// itself (EncodeFullChunks).
  int chunk_rows = 0;
  /// Rows the producer expects to write (0: unknown). A snapshot series' chunks are no longer
  /// than this, so a short trial's file is not padded to a long one's chunk size.
  int expected_rows = 0;
};

/// The values in one row of `s` (a time series' columns, a snapshot's rows × columns).
inline std::size_t ValuesPerRow(const SeriesSpec& s) {
  return static_cast<std::size_t>(s.rows > 0 ? s.rows * s.columns : s.columns);
}

/// The rows (or snapshots) per HDF5 chunk of `s` in its file: `s.chunk_rows` when set, else
/// chunks of about 32 KiB along time (at most 4096 rows) and never more than `s.expected_rows`.
int ChunkRows(const SeriesSpec& s);

/// Root attributes of a trajectory file.
struct TrajectoryAttributes {
  std::string key;
  std::uint64_t seed = 0;
  std::string study;
  std::string parameters_json;
  std::string homeo_version;
  std::string model_version;
};

/// One full HDF5 chunk of a time series, already shuffled and deflated by its producer.
struct EncodedBlock {
  std::vector<unsigned char> bytes;
  std::uint64_t rows = 0;  ///< rows it holds (≤ chunk_rows); 0: no encoded block for this series
};

/// A block of rows for every series of a file, row-major, appended together.
struct TrajectoryChunk {
  std::vector<std::vector<double>> data;  ///< data[i] for series i: whole rows / snapshots
  std::vector<EncodedBlock> encoded;      ///< encoded[i].rows > 0: series i comes encoded instead
};

/// Encodes, in the calling (producer) thread, every series of `chunk` with a `chunk_rows` that
/// holds exactly that many rows or snapshots, and, when `last` (the producer's last chunk), also
/// every such series that holds fewer, padded to full size: HDF5's byte shuffle, then one zlib
/// stream whose six low-order byte planes are stored blocks and whose two sign/exponent planes
/// are one dynamic-Huffman block of literals and runs (docs/storage.md "Encoding on the
/// workers"). Any HDF5 reader decodes it with the dataset's standard shuffle + deflate filters.
/// The writer stores the bytes as they are, so encoding runs on the workers in parallel. An
/// encoded series' raw buffer is left empty with its capacity, for the producer to refill.
void EncodeFullChunks(TrajectoryChunk& chunk, const std::vector<SeriesSpec>& series, bool last);
/// What a producer sends after EncodeFullChunks: the encoded blocks and the raw rows of the series
/// that were not encoded, moved out of `chunk`. The raw buffers of the encoded series stay in
/// `chunk`, empty with their capacity, so the producer refills them without allocating.
TrajectoryChunk TakeForSending(TrajectoryChunk& chunk);

/// Writer of one trajectory file. Not thread-safe: used by the single writer thread.
class TrajectoryFile {
 public:
  /// Creates `<final_path>.tmp` with the given datasets and attributes.
  TrajectoryFile(const std::string& final_path, const std::vector<SeriesSpec>& series,
                 const TrajectoryAttributes& attrs, int deflate_level = 1);
  ~TrajectoryFile();  ///< Abandons an uncommitted file (closed and removed).
  TrajectoryFile(const TrajectoryFile&) = delete;
  TrajectoryFile& operator=(const TrajectoryFile&) = delete;

  /// Goes on with a file kept by SaveCopy (a learning run resumed from its checkpoint): copies
  /// `copy_path` to `<final_path>.tmp` and opens it for appending. Its datasets must be those of
  /// `series` (StorageError otherwise); appending continues after their rows.
  static std::unique_ptr<TrajectoryFile> Resume(const std::string& final_path, const std::vector<SeriesSpec>& series,
                                                const std::string& copy_path);

  /// Appends a chunk (data[i].size() must be a multiple of series i's row size); no flush.
  void Append(const TrajectoryChunk& chunk);
  /// Keeps the file so far at `copy_path`: flushes and closes `<final>.tmp` (a closed HDF5 file is
  /// whole), copies it to `copy_path` durably (`copy_path.tmp`, fsync, rename, fsync of its
  /// directory) and opens `<final>.tmp` again to go on appending.
  void SaveCopy(const std::string& copy_path);
  /// Flushes, closes and renames `<final>.tmp` to `<final>`. After it the object is inert.
  void Commit();

  const std::string& final_path() const { return final_path_; }
  /// Rows of the time dataset "t" appended so far.
  std::int64_t Rows() const;

 private:
  struct Impl;
  TrajectoryFile(const std::string& final_path, const std::vector<SeriesSpec>& series);  ///< opens an existing .tmp
  std::unique_ptr<Impl> impl_;
  std::string final_path_;
};

/// Reads one dataset of doubles from an HDF5 file (for tests and analysis).
/// dims receives the dataset's shape.
std::vector<double> ReadDataset(const std::string& path, const std::string& dataset,
                                std::vector<std::uint64_t>* dims = nullptr);
/// Reads a string attribute of the root group.
std::string ReadRootAttribute(const std::string& path, const std::string& name);
/// True if the file opens as HDF5 and has dataset "t" (with `expected_rows` rows, if ≥ 0).
bool IsReadableTrajectory(const std::string& path, std::int64_t expected_rows = -1);
/// The HDF5 library version, e.g. "1.10.8".
std::string Hdf5Version();

}  // namespace homeo::data
