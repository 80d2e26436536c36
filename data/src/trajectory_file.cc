#include "homeo/data/trajectory_file.h"

#include <hdf5.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>

#include <fcntl.h>
#include <unistd.h>
#include <utility>
#include <vector>

#include "homeo/data/storage_error.h"
#include "zlib_block.h"

namespace homeo::data {
namespace {

/// The system error behind a failed HDF5 call, when it is one of the storage errors a user can
/// act on (disk full, file too large, quota, read-only, I/O error, permission), else "".
std::string SystemReason() {
  const int e = errno;
  switch (e) {
    case ENOSPC:
    case EFBIG:
    case EDQUOT:
    case EROFS:
    case EIO:
    case EACCES:
      return std::string(" (") + std::strerror(e) + ")";
    default:
      return "";
  }
}

/// The text of an HDF5 error message class (major or minor), "" if it has none.
std::string Hdf5Message(hid_t id) {
  H5E_type_t type;
  const ssize_t n = H5Eget_msg(id, &type, nullptr, 0);
  if (n <= 0) return "";
  std::string s(static_cast<std::size_t>(n) + 1, '\0');
  if (H5Eget_msg(id, &type, s.data(), s.size()) < 0) return "";
  s.resize(static_cast<std::size_t>(n));
  return s;
}

/// `s` on one line: each run of control characters (HDF5's file driver puts ctime()'s newline in
/// its descriptions) becomes one space, none before a comma or at the end.
std::string OneLine(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    if (!std::iscntrl(static_cast<unsigned char>(s[i]))) {
      out += s[i++];
      continue;
    }
    while (i < s.size() && std::iscntrl(static_cast<unsigned char>(s[i]))) ++i;
    if (i < s.size() && s[i] != ',') out += ' ';
  }
  return out;
}

/// HDF5's own account of the call that just failed: the calling thread's error stack (one per
/// thread in a thread-safe HDF5), from the API function down to where the error was detected,
/// as " (HDF5: function: description [major: minor]; ...)", or "" when the stack is empty.
/// Clears the stack.
std::string Hdf5Stack() {
  struct Entry {
    std::string function, description;
    hid_t major, minor;
  };
  std::vector<Entry> entries;
  // Only copies in the walk: the message texts are looked up after it, once the stack is no
  // longer being read.
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
        try {
          static_cast<std::vector<Entry>*>(data)->push_back(
              {e->func_name ? e->func_name : "", OneLine(e->desc ? e->desc : ""), e->maj_num, e->min_num});
          return 0;
        } catch (...) {
          return -1;  // no exception may cross HDF5's C frames; stop the walk
        }
      },
      &entries);
  std::string out;
  for (const Entry& e : entries) {
    out += out.empty() ? " (HDF5: " : "; ";
    out += e.function;
    if (!e.description.empty()) out += (e.function.empty() ? "" : ": ") + e.description;
    const std::string major = Hdf5Message(e.major), minor = Hdf5Message(e.minor);
    if (!major.empty() || !minor.empty())
      out += " [" + major + (major.empty() || minor.empty() ? "" : ": ") + minor + "]";
  }
  if (!out.empty()) out += ")";
  H5Eclear2(H5E_DEFAULT);
  return out;
}

/// Throws the StorageError of a failed HDF5 call: "HDF5: <what> failed", the system error if it
/// is one a user can act on, then HDF5's error stack.
[[noreturn]] void ThrowHdf5(const std::string& what) {
  const std::string reason = SystemReason();  // errno first: walking the stack may change it
  throw StorageError("HDF5: " + what + " failed" + reason + Hdf5Stack());
}

/// RAII owner of an HDF5 identifier with its matching close function.
class Hid {
 public:
  using Closer = herr_t (*)(hid_t);
  Hid() = default;
  Hid(hid_t id, Closer closer, const char* what) : id_(id), closer_(closer) {
    if (id_ < 0) ThrowHdf5(what);
  }
  ~Hid() { Reset(); }
  Hid(Hid&& o) noexcept : id_(std::exchange(o.id_, -1)), closer_(o.closer_) {}
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) {
      Reset();
      id_ = std::exchange(o.id_, -1);
      closer_ = o.closer_;
    }
    return *this;
  }
  hid_t get() const { return id_; }
  /// Gives up ownership without closing.
  hid_t Release() { return std::exchange(id_, -1); }
  void Reset() {
    if (id_ >= 0 && closer_) closer_(id_);
    id_ = -1;
  }

 private:
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

void Check(herr_t rc, const char* what) {
  if (rc < 0) ThrowHdf5(what);
}

/// Silences HDF5's default error stack printing (per thread: Debian's HDF5 is built
/// thread-safe, with one error stack per thread); errors become StorageError instead.
void QuietHdf5() {
  thread_local bool quiet = false;
  if (!quiet) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    quiet = true;
  }
}

void WriteStringAttribute(hid_t obj, const char* name, const std::string& value) {
  Hid type(H5Tcopy(H5T_C_S1), H5Tclose, "H5Tcopy");
  Check(H5Tset_size(type.get(), value.empty() ? 1 : value.size()), "H5Tset_size");
  Check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "H5Tset_cset");
  Hid space(H5Screate(H5S_SCALAR), H5Sclose, "H5Screate");
  Hid attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose, "H5Acreate2");
  const char* data = value.empty() ? "" : value.c_str();
  Check(H5Awrite(attr.get(), type.get(), data), "H5Awrite");
}

void WriteU64Attribute(hid_t obj, const char* name, std::uint64_t value) {
  Hid space(H5Screate(H5S_SCALAR), H5Sclose, "H5Screate");
  Hid attr(H5Acreate2(obj, name, H5T_NATIVE_UINT64, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose, "H5Acreate2");
  Check(H5Awrite(attr.get(), H5T_NATIVE_UINT64, &value), "H5Awrite");
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
  return s;
}

}  // namespace

struct TrajectoryFile::Impl {
  struct Series {
    SeriesSpec spec;
    Hid dataset;
    hsize_t count = 0;  // rows (time series) or snapshots so far
    std::size_t row_size = 0;
  };
  std::string tmp_path;
  Hid file;
  std::vector<Series> series;
  bool committed = false;
  bool deflated = true;  // the datasets carry the deflate filter that encoded blocks assume
};

TrajectoryFile::TrajectoryFile(const std::string& final_path, const std::vector<SeriesSpec>& series,
                               const TrajectoryAttributes& attrs, int deflate_level)
    : impl_(std::make_unique<Impl>()), final_path_(final_path) {
  errno = 0;
  QuietHdf5();
  impl_->tmp_path = final_path + ".tmp";
  impl_->deflated = deflate_level > 0;
  // No object timestamps: identical trials give identical files.
  Hid fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose, "H5Pcreate");
  Check(H5Pset_obj_track_times(fcpl.get(), false), "H5Pset_obj_track_times");  // the root group's
  // The HDF5 1.10 file format: its compact object headers and chunk indexes (an extensible array
  // per growing dataset instead of a 2 KiB B-tree node) keep a short trial's file close to the
  // size of its rows (docs/storage.md "File size"). Readable by HDF5 1.10 and later.
  Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "H5Pcreate");
  Check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_V110), "H5Pset_libver_bounds");
  impl_->file = Hid(H5Fcreate(impl_->tmp_path.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose,
                    ("create " + impl_->tmp_path).c_str());
  hid_t f = impl_->file.get();
  WriteStringAttribute(f, "key", attrs.key);
  WriteU64Attribute(f, "seed", attrs.seed);
  WriteStringAttribute(f, "study", attrs.study);
  WriteStringAttribute(f, "parameters", attrs.parameters_json);
  WriteStringAttribute(f, "homeo_version", attrs.homeo_version);
  WriteStringAttribute(f, "model_version", attrs.model_version);

  Hid lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose, "H5Pcreate");
  Check(H5Pset_create_intermediate_group(lcpl.get(), 1), "H5Pset_create_intermediate_group");
  // Groups ("controller/", "model/", ...) made here, without timestamps: version-2 object headers
  // would store their creation time, and identical trials would no longer give identical files.
  Hid gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose, "H5Pcreate");
  Check(H5Pset_obj_track_times(gcpl.get(), false), "H5Pset_obj_track_times");
  for (const auto& s : series) {
    for (std::size_t slash = s.name.find('/'); slash != std::string::npos; slash = s.name.find('/', slash + 1)) {
      const std::string group = s.name.substr(0, slash);
      if (H5Lexists(f, group.c_str(), H5P_DEFAULT) > 0) continue;
      Hid g(H5Gcreate2(f, group.c_str(), lcpl.get(), gcpl.get(), H5P_DEFAULT), H5Gclose,
            ("create group " + group).c_str());
    }
  }
  for (const auto& s : series) {
    Impl::Series out;
    out.spec = s;
    const bool snapshot = s.rows > 0;
    out.row_size = static_cast<std::size_t>(snapshot ? s.rows * s.columns : s.columns);
    const int rank = snapshot ? 3 : (s.columns == 1 && s.column_names.empty() ? 1 : 2);
    hsize_t dims[3] = {0, 0, 0}, maxdims[3], chunk[3];
    dims[1] = maxdims[1] = static_cast<hsize_t>(snapshot ? s.rows : s.columns);
    dims[2] = maxdims[2] = static_cast<hsize_t>(s.columns);
    maxdims[0] = H5S_UNLIMITED;
    chunk[0] = static_cast<hsize_t>(ChunkRows(s));
    chunk[1] = dims[1];
    chunk[2] = dims[2];
    Hid space(H5Screate_simple(rank, dims, maxdims), H5Sclose, "H5Screate_simple");
    Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "H5Pcreate");
    Check(H5Pset_chunk(dcpl.get(), rank, chunk), "H5Pset_chunk");
    Check(H5Pset_shuffle(dcpl.get()), "H5Pset_shuffle");
    if (deflate_level > 0) Check(H5Pset_deflate(dcpl.get(), deflate_level), "H5Pset_deflate");
    Check(H5Pset_obj_track_times(dcpl.get(), false), "H5Pset_obj_track_times");
    out.dataset = Hid(H5Dcreate2(f, s.name.c_str(), H5T_IEEE_F64LE, space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT),
                      H5Dclose, ("create dataset " + s.name).c_str());
    if (!s.unit.empty()) WriteStringAttribute(out.dataset.get(), "unit", s.unit);
    if (!s.column_names.empty()) WriteStringAttribute(out.dataset.get(), "columns", Join(s.column_names));
    impl_->series.push_back(std::move(out));
  }
  // Not flushed here: the file is flushed once, at Commit (docs/storage.md "Write protocol").
}

namespace {

/// `from` copied to `to` so that a crash leaves either the old `to` or the whole copy: written as
/// `to.tmp`, fsynced, renamed, and the directory fsynced.
void CopyDurably(const std::string& from, const std::string& to) {
  namespace fs = std::filesystem;
  const std::string tmp = to + ".tmp";
  std::error_code ec;
  fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
  if (ec) throw StorageError("copying " + from + " to " + tmp + ": " + ec.message());
  auto sync = [](const std::string& path, int flags) {
    const int fd = ::open(path.c_str(), flags);
    if (fd < 0 || ::fsync(fd) != 0) {
      const std::string why = std::strerror(errno);
      if (fd >= 0) ::close(fd);
      throw StorageError("syncing " + path + ": " + why);
    }
    ::close(fd);
  };
  sync(tmp, O_RDONLY);
  fs::rename(tmp, to, ec);
  if (ec) throw StorageError("renaming " + tmp + ": " + ec.message());
  const fs::path dir = fs::path(to).parent_path();
  sync(dir.empty() ? std::string(".") : dir.string(), O_RDONLY | O_DIRECTORY);
}

Hid WriteAccess() {
  Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "H5Pcreate");
  Check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_V110), "H5Pset_libver_bounds");
  return fapl;
}

}  // namespace

TrajectoryFile::TrajectoryFile(const std::string& final_path, const std::vector<SeriesSpec>& series)
    : impl_(std::make_unique<Impl>()), final_path_(final_path) {
  errno = 0;
  QuietHdf5();
  impl_->tmp_path = final_path + ".tmp";
  impl_->file = Hid(H5Fopen(impl_->tmp_path.c_str(), H5F_ACC_RDWR, WriteAccess().get()), H5Fclose,
                    ("open " + impl_->tmp_path).c_str());
  for (const auto& s : series) {
    Impl::Series in;
    in.spec = s;
    const bool snapshot = s.rows > 0;
    in.row_size = ValuesPerRow(s);
    in.dataset = Hid(H5Dopen2(impl_->file.get(), s.name.c_str(), H5P_DEFAULT), H5Dclose,
                     ("open dataset " + s.name + " in " + impl_->tmp_path).c_str());
    Hid space(H5Dget_space(in.dataset.get()), H5Sclose, "H5Dget_space");
    const int rank = snapshot ? 3 : (s.columns == 1 && s.column_names.empty() ? 1 : 2);
    hsize_t dims[3] = {0, 0, 0};
    if (H5Sget_simple_extent_ndims(space.get()) != rank || H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 ||
        (rank >= 2 && dims[1] != static_cast<hsize_t>(snapshot ? s.rows : s.columns)) ||
        (rank == 3 && dims[2] != static_cast<hsize_t>(s.columns)))
      throw StorageError(impl_->tmp_path + ": dataset " + s.name + " is not of the shape this trial records");
    in.count = dims[0];
    impl_->series.push_back(std::move(in));
  }
  if (!impl_->series.empty()) {  // the datasets carry deflate, as encoded blocks assume, or none has it
    Hid dcpl(H5Dget_create_plist(impl_->series.front().dataset.get()), H5Pclose, "H5Dget_create_plist");
    unsigned flags = 0;
    std::size_t n = 0;
    impl_->deflated =
        H5Pget_filter_by_id2(dcpl.get(), H5Z_FILTER_DEFLATE, &flags, &n, nullptr, 0, nullptr, nullptr) >= 0;
    H5Eclear2(H5E_DEFAULT);
  }
}

std::unique_ptr<TrajectoryFile> TrajectoryFile::Resume(const std::string& final_path,
                                                       const std::vector<SeriesSpec>& series,
                                                       const std::string& copy_path) {
  std::error_code ec;
  std::filesystem::copy_file(copy_path, final_path + ".tmp", std::filesystem::copy_options::overwrite_existing, ec);
  if (ec) throw StorageError("copying " + copy_path + " to " + final_path + ".tmp: " + ec.message());
  try {
    return std::unique_ptr<TrajectoryFile>(new TrajectoryFile(final_path, series));
  } catch (...) {
    std::filesystem::remove(final_path + ".tmp", ec);
    throw;
  }
}

void TrajectoryFile::SaveCopy(const std::string& copy_path) {
  if (impl_->committed) throw std::logic_error("SaveCopy of a committed trajectory file");
  errno = 0;
  std::vector<SeriesSpec> specs;
  for (const auto& s : impl_->series) specs.push_back(s.spec);
  impl_->series.clear();
  if (H5Fclose(impl_->file.Release()) < 0) ThrowHdf5("closing " + impl_->tmp_path);
  CopyDurably(impl_->tmp_path, copy_path);
  TrajectoryFile reopened(final_path_, specs);
  impl_ = std::move(reopened.impl_);
}

int ChunkRows(const SeriesSpec& s) {
  if (s.chunk_rows > 0) return s.chunk_rows;  // the producer's choice
  // ~32 KiB chunks along time, and never more rows than the producer expects to write.
  const std::size_t row_bytes = std::max<std::size_t>(1, ValuesPerRow(s)) * sizeof(double);
  int rows = static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(4096, 32768 / row_bytes)));
  if (s.expected_rows > 0) rows = std::min(rows, s.expected_rows);
  return rows;
}

TrajectoryFile::~TrajectoryFile() {
  if (impl_ && !impl_->committed) {
    impl_->series.clear();
    impl_->file.Reset();
    std::remove(impl_->tmp_path.c_str());
  }
}

std::int64_t TrajectoryFile::Rows() const {
  for (const auto& s : impl_->series)
    if (s.spec.name == "t") return static_cast<std::int64_t>(s.count);
  return 0;
}

void TrajectoryFile::Append(const TrajectoryChunk& chunk) {
  errno = 0;
  if (chunk.data.size() != impl_->series.size()) throw StorageError("trajectory chunk has the wrong number of series");
  for (std::size_t i = 0; i < chunk.data.size(); ++i) {
    auto& s = impl_->series[i];
    const auto& d = chunk.data[i];
    if (i < chunk.encoded.size() && chunk.encoded[i].rows > 0) {
      const EncodedBlock& e = chunk.encoded[i];
      const auto cr = static_cast<std::uint64_t>(s.spec.chunk_rows);
      if (!impl_->deflated) throw StorageError("encoded block for " + s.spec.name + " in a file without deflate");
      if (cr == 0 || e.rows > cr || s.count % cr != 0)
        throw StorageError("encoded block for " + s.spec.name + " is not one aligned chunk");
      const bool snapshot = s.spec.rows > 0;
      hsize_t new_dims[3] = {s.count + e.rows, static_cast<hsize_t>(snapshot ? s.spec.rows : s.spec.columns),
                             static_cast<hsize_t>(s.spec.columns)};
      Check(H5Dset_extent(s.dataset.get(), new_dims), "H5Dset_extent");
      hsize_t offset[3] = {s.count, 0, 0};
      Check(H5Dwrite_chunk(s.dataset.get(), H5P_DEFAULT, 0, offset, e.bytes.size(), e.bytes.data()),
            ("write chunk of " + s.spec.name).c_str());
      s.count += e.rows;
      continue;
    }
    if (d.empty()) continue;
    if (d.size() % s.row_size != 0) throw StorageError("trajectory chunk for " + s.spec.name + " is not whole rows");
    const hsize_t n = d.size() / s.row_size;
    const bool snapshot = s.spec.rows > 0;
    const int rank = snapshot ? 3 : (s.spec.columns == 1 && s.spec.column_names.empty() ? 1 : 2);
    hsize_t new_dims[3] = {s.count + n, static_cast<hsize_t>(snapshot ? s.spec.rows : s.spec.columns),
                           static_cast<hsize_t>(s.spec.columns)};
    Check(H5Dset_extent(s.dataset.get(), new_dims), "H5Dset_extent");
    Hid fspace(H5Dget_space(s.dataset.get()), H5Sclose, "H5Dget_space");
    hsize_t start[3] = {s.count, 0, 0};
    hsize_t count[3] = {n, new_dims[1], new_dims[2]};
    Check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), "H5Sselect_hyperslab");
    Hid mspace(H5Screate_simple(rank, count, nullptr), H5Sclose, "H5Screate_simple");
    Check(H5Dwrite(s.dataset.get(), H5T_NATIVE_DOUBLE, mspace.get(), fspace.get(), H5P_DEFAULT, d.data()),
          ("write " + s.spec.name).c_str());
    s.count += n;
  }
  // No flush here: an uncommitted file is never read (resume deletes every .tmp and reruns its
  // trial), and a flush per chunk rewrote the metadata and recompressed the partial snapshot
  // chunks every time (docs/storage.md "HDF5 trajectory files").
}

void TrajectoryFile::Commit() {
  if (impl_->committed) return;
  errno = 0;
  Check(H5Fflush(impl_->file.get(), H5F_SCOPE_GLOBAL), "H5Fflush");
  impl_->series.clear();
  const herr_t rc = H5Fclose(impl_->file.Release());
  if (rc < 0) ThrowHdf5("closing " + impl_->tmp_path);
  std::error_code ec;
  std::filesystem::rename(impl_->tmp_path, final_path_, ec);
  if (ec) throw StorageError("renaming " + impl_->tmp_path + ": " + ec.message());
  impl_->committed = true;
}

void EncodeFullChunks(TrajectoryChunk& chunk, const std::vector<SeriesSpec>& series, bool last) {
  chunk.encoded.resize(series.size());
  // Per producer thread: scratch space that only grows (a fresh zero-filled buffer of the raw
  // size per block, and page faults on it, cost more than the encoding itself).
  thread_local std::vector<unsigned char> shuffled, stream;
  for (std::size_t i = 0; i < series.size() && i < chunk.data.size(); ++i) {
    const SeriesSpec& s = series[i];
    auto& d = chunk.data[i];
    const std::size_t row = ValuesPerRow(s);
    const std::size_t full = static_cast<std::size_t>(s.chunk_rows) * row;
    if (s.chunk_rows <= 0 || row == 0 || d.empty() || d.size() > full || (!last && d.size() != full) ||
        d.size() % row != 0)
      continue;
    const std::uint64_t rows = d.size() / row;
    d.resize(full, 0.0);  // a last, partial chunk is stored full-size; HDF5 ignores the excess
    const std::size_t len = detail::EncodeShuffledDoubles(d.data(), d.size(), shuffled, stream);
    EncodedBlock& out = chunk.encoded[i];
    out.bytes.assign(stream.data(), stream.data() + len);
    out.rows = rows;
    d.clear();  // the rows travel encoded; the producer may refill this buffer (its capacity stays)
  }
}

TrajectoryChunk TakeForSending(TrajectoryChunk& chunk) {
  TrajectoryChunk out;
  out.data.resize(chunk.data.size());
  out.encoded = std::move(chunk.encoded);
  chunk.encoded.clear();
  for (std::size_t i = 0; i < chunk.data.size(); ++i)
    if (i >= out.encoded.size() || out.encoded[i].rows == 0) std::swap(out.data[i], chunk.data[i]);
  return out;
}

namespace {

/// File access for reading: HDF5's file locks where the filesystem has them, none where it has
/// not (an NFS mount without lockd: `homeo merge` and `status` read shards there, docs/cluster.md).
Hid ReadAccess() {
  Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "H5Pcreate");
  Check(H5Pset_file_locking(fapl.get(), true, true), "H5Pset_file_locking");
  return fapl;
}

}  // namespace

std::vector<double> ReadDataset(const std::string& path, const std::string& dataset,
                                std::vector<std::uint64_t>* dims_out) {
  QuietHdf5();
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, ReadAccess().get()), H5Fclose, ("open " + path).c_str());
  Hid ds(H5Dopen2(file.get(), dataset.c_str(), H5P_DEFAULT), H5Dclose,
         ("open dataset " + dataset + " in " + path).c_str());
  Hid space(H5Dget_space(ds.get()), H5Sclose, "H5Dget_space");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw StorageError("HDF5: rank of " + dataset + Hdf5Stack());
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  std::size_t total = 1;
  for (auto d : dims) total *= d;
  std::vector<double> out(total);
  if (total > 0) Check(H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), "H5Dread");
  if (dims_out) dims_out->assign(dims.begin(), dims.end());
  return out;
}

std::string ReadRootAttribute(const std::string& path, const std::string& name) {
  QuietHdf5();
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, ReadAccess().get()), H5Fclose, ("open " + path).c_str());
  Hid attr(H5Aopen(file.get(), name.c_str(), H5P_DEFAULT), H5Aclose, ("open attribute " + name).c_str());
  Hid type(H5Aget_type(attr.get()), H5Tclose, "H5Aget_type");
  const std::size_t size = H5Tget_size(type.get());
  std::string s(size, '\0');
  Check(H5Aread(attr.get(), type.get(), s.data()), "H5Aread");
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

bool IsReadableTrajectory(const std::string& path, std::int64_t expected_rows) {
  QuietHdf5();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || H5Fis_hdf5(path.c_str()) <= 0) return false;
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, ReadAccess().get());
  if (f < 0) return false;
  bool ok = H5Lexists(f, "t", H5P_DEFAULT) > 0;
  if (ok && expected_rows >= 0) {
    hid_t ds = H5Dopen2(f, "t", H5P_DEFAULT);
    hid_t sp = ds >= 0 ? H5Dget_space(ds) : -1;
    ok = sp >= 0 && H5Sget_simple_extent_npoints(sp) == expected_rows;
    if (sp >= 0) H5Sclose(sp);
    if (ds >= 0) H5Dclose(ds);
  }
  H5Fclose(f);
  return ok;
}

std::string Hdf5Version() {
  unsigned maj = 0, min = 0, rel = 0;
  H5get_libversion(&maj, &min, &rel);
  return std::to_string(maj) + "." + std::to_string(min) + "." + std::to_string(rel);
}

}  // namespace homeo::data
