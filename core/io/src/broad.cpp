// BROAD HDF5 trials as published (Laidig, Caruso, Cereatti, Seel, "BROAD — A Benchmark for Robust Inertial Orientation
// Estimation", Data 6(7) 72, 2021): datasets imu_gyr (N×3, rad/s), imu_acc (N×3, m/s²), imu_mag (N×3, µT), opt_quat
// (N×4, w x y z, IMU → ENU), movement (N, bool), attribute sampling_rate (Hz).
//
// The optical reference has gaps (NaN quaternions while markers are occluded): those
// samples keep the last valid reference and are excluded from evaluation (eval = 0), as
// the benchmark ignores them. Every other defect is an error naming file and dataset.
//
// A file can make libhdf5 read other files: external links, external raw storage, virtual
// datasets. None is followed; libhdf5 is given the file's bytes (an image in memory), never
// its path, and each dataset is checked for all of these before its extent is read.
#include <H5Cpp.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string_view>

#include "afckf/core/estimator.hpp"
#include "afckf/core/inputs.hpp"
#include "afckf/core/params.hpp"
#include "afckf/core/text.hpp"
#include "afckf/io/trial.hpp"

namespace afckf {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw InputError(path + ": " + what); }

/// The datasets of a BROAD trial, all in the root group.
constexpr std::string_view kDatasets[] = {"imu_gyr", "imu_acc", "imu_mag", "opt_quat", "movement"};

/// The most rows a dataset may have: BROAD's trials have about 10⁵ (at 286 Hz); 10⁷ is
/// nearly 3 h at 1 kHz and still fits in memory with every dataset read whole, while a
/// crafted extent (a chunked dataset claims 2⁴⁰ rows without storing them) is refused before
/// anything is allocated for it.
constexpr hsize_t kMaxRows = 10'000'000;

/// The highest sampling_rate taken, Hz: far above any MARG sensor's (tens of kHz at most).
constexpr double kHighestRateHz = 1e6;

/// The largest file read_broad_hdf5 reads into memory: BROAD's are 4 MB; 10⁷ rows of the
/// five datasets uncompressed are about 1 GB.
constexpr std::size_t kMaxFileBytes = std::size_t{2} << 30;

/// The largest chunk read: libhdf5 allocates a whole chunk to read any of it, and a crafted
/// chunk shape (6 × 67108867 on a 6 × 3 dataset) asked for gigabytes. BROAD's are 1.3 MB.
constexpr hsize_t kMaxChunkBytes = hsize_t{64} << 20;

/// An external link is never followed, whatever name reaches it: libhdf5 calls this before
/// it opens the link's file, and a failure ends the traversal there. Set on the access list
/// of every lookup and dataset open, behind the explicit link checks of open_dataset.
herr_t refuse_external_link(const char*, const char*, const char*, const char*, unsigned*, hid_t, void*) {
  return -1;
}

const char* type_class_name(H5T_class_t cls) {
  switch (cls) {
    case H5T_INTEGER: return "integer";
    case H5T_FLOAT: return "floating point";
    case H5T_TIME: return "time";
    case H5T_STRING: return "string";
    case H5T_BITFIELD: return "bitfield";
    case H5T_OPAQUE: return "opaque";
    case H5T_COMPOUND: return "compound";
    case H5T_REFERENCE: return "reference";
    case H5T_ENUM: return "enum (h5py's bool)";
    case H5T_VLEN: return "variable-length";
    case H5T_ARRAY: return "array";
    default: return "unknown";
  }
}

/// What a dataset holds: real numbers (the sensors and the reference), or 0/1 flags
/// (movement, a bool in BROAD's files).
enum class Values { kReal, kFlags };

/// Checks the link `name` of the root group and follows it only within this file: a hard
/// link, or a soft link to another of kDatasets that is itself a hard link. External and
/// user-defined links are refused, naming where they lead.
void check_link(hid_t file, const std::string& path, const std::string& name, hid_t lapl) {
  H5L_info_t info{};
  if (H5Lget_info(file, name.c_str(), &info, lapl) < 0) fail(path, "link '" + name + "' cannot be read (corrupt)");
  if (info.type == H5L_TYPE_HARD) return;
  std::string value(std::min<std::size_t>(info.u.val_size, 1 << 16), '\0');
  if (value.empty() || H5Lget_val(file, name.c_str(), value.data(), value.size(), lapl) < 0)
    fail(path, "dataset '" + name + "' is a link whose value cannot be read (corrupt)");
  if (info.type == H5L_TYPE_SOFT) {
    std::string target(value.c_str());
    if (!target.empty() && target.front() == '/') target.erase(0, 1);
    H5L_info_t to{};
    const bool expected = std::find(std::begin(kDatasets), std::end(kDatasets), target) != std::end(kDatasets);
    if (!expected || H5Lget_info(file, target.c_str(), &to, lapl) < 0 || to.type != H5L_TYPE_HARD)
      fail(path, "dataset '" + name + "' is a soft link to '" + excerpt(value.c_str()) +
                     "'; a link is followed only to another of imu_gyr, imu_acc, imu_mag, opt_quat, movement");
    return;
  }
  if (info.type == H5L_TYPE_EXTERNAL) {
    unsigned flags = 0;
    const char* target_file = nullptr;
    const char* target_object = nullptr;
    if (H5Lunpack_elink_val(value.data(), value.size(), &flags, &target_file, &target_object) < 0 ||
        target_file == nullptr || target_object == nullptr)
      fail(path, "dataset '" + name + "' is an external link (to another file; corrupt)");
    fail(path, "dataset '" + name + "' is an external link to '" + excerpt(target_object) + "' in '" +
                   excerpt(target_file, 256) + "'; only the given file is read");
  }
  fail(path, "dataset '" + name + "' is a user-defined link (type " + std::to_string(static_cast<int>(info.type)) +
                 "); only datasets of the file itself are read");
}

/// Refuses what would make a dataset's values come from anywhere but its own stored bytes:
/// a virtual dataset (mapped from other datasets, in other files too), external raw storage
/// (bytes of any file named in the header); and a filter this libhdf5 lacks (which it would
/// only call a read error). Called before the dataspace is read: libhdf5 may open a virtual
/// dataset's sources for it. Storage never written is check_written's.
void check_storage_kind(const H5::DataSet& ds, const std::string& path, const std::string& name) {
  const H5::DSetCreatPropList create = ds.getCreatePlist();
  const hid_t dcpl = create.getId();
  const H5D_layout_t layout = H5Pget_layout(dcpl);
  if (layout == H5D_VIRTUAL)
    fail(path, "dataset '" + name + "' is a virtual dataset (its values would come from other datasets or files)");
  if (layout != H5D_CONTIGUOUS && layout != H5D_CHUNKED && layout != H5D_COMPACT)
    fail(path, "dataset '" + name + "' has an unknown storage layout");
  const int external = H5Pget_external_count(dcpl);
  if (external != 0) {
    char file_name[256] = {};
    off_t offset = 0;
    hsize_t size = 0;
    if (external < 0 || H5Pget_external(dcpl, 0, sizeof file_name, file_name, &offset, &size) < 0)
      fail(path, "dataset '" + name + "' stores its values in external files (corrupt list)");
    fail(path, "dataset '" + name + "' stores its values in external file '" + excerpt(file_name, 256) +
                   "'; only the given file is read");
  }
  const int filters = H5Pget_nfilters(dcpl);
  if (filters < 0) fail(path, "dataset '" + name + "' has a corrupt filter pipeline");
  for (int i = 0; i < filters; ++i) {
    unsigned flags = 0, config = 0;
    std::size_t values = 0;
    char filter_name[128] = {};
    const H5Z_filter_t id = H5Pget_filter2(dcpl, static_cast<unsigned>(i), &flags, &values, nullptr,
                                           sizeof filter_name, filter_name, &config);
    if (id < 0) fail(path, "dataset '" + name + "' has a corrupt filter pipeline");
    if (H5Zfilter_avail(id) <= 0)
      fail(path, "dataset '" + name + "' is stored with HDF5 filter " + std::to_string(id) +
                     (filter_name[0] != '\0' ? " ('" + excerpt(filter_name) + "')" : std::string()) +
                     ", which this HDF5 library does not have (BROAD's files use deflate)");
  }
}

/// Refuses a dataset of extent `dims` whose storage was never (fully) written: contiguous
/// storage not allocated, or a chunked dataset missing some of its chunks; and compact
/// storage of another size than the extent's (libhdf5 1.10 copies the extent's size out of
/// the stored bytes unchecked: a crafted header made it read past them, in the library).
void check_written(const H5::DataSet& ds, const std::string& path, const std::string& name, int rank,
                   const hsize_t (&dims)[2]) {
  if (dims[0] == 0) return;  // nothing to read (an empty trial is refused as such)
  const hid_t id = ds.getId();
  const H5::DSetCreatPropList create = ds.getCreatePlist();
  const H5D_layout_t layout = H5Pget_layout(create.getId());
  if (layout == H5D_CONTIGUOUS) {
    H5D_space_status_t status = H5D_SPACE_STATUS_ERROR;
    if (H5Dget_space_status(id, &status) < 0 || status != H5D_SPACE_STATUS_ALLOCATED)
      fail(path, "dataset '" + name + "' was never written (no storage allocated)");
  } else if (layout == H5D_COMPACT) {
    const hsize_t expected = dims[0] * (rank == 2 ? dims[1] : 1) * ds.getDataType().getSize();
    const hsize_t stored = H5Dget_storage_size(id);
    if (stored != expected)
      fail(path, "dataset '" + name + "' has " + std::to_string(stored) + " bytes of compact storage for " +
                     std::to_string(expected) + " bytes of values (corrupt)");
  } else if (layout == H5D_CHUNKED) {
    hsize_t chunk[2] = {0, 0};
    if (H5Pget_chunk(create.getId(), rank, chunk) != rank || chunk[0] == 0 || (rank == 2 && chunk[1] == 0))
      fail(path, "dataset '" + name + "' has a corrupt chunk shape");
    const hsize_t type_size = ds.getDataType().getSize();  // 1 to 8 bytes: checked before
    if (chunk[0] > kMaxChunkBytes / type_size || (rank == 2 && chunk[1] > kMaxChunkBytes / type_size / chunk[0])) {
      const std::string rows = std::to_string(chunk[0]), cols = std::to_string(rank == 2 ? chunk[1] : 1);
      fail(path, "dataset '" + name + "' has chunks of " + rows + "x" + cols + " values, over " +
                     std::to_string(kMaxChunkBytes) + " bytes");
    }
    // Rank and extent are checked (at most 10⁷ rows), so the product does not overflow.
    hsize_t expected = 1;
    for (int d = 0; d < rank; ++d) expected *= (dims[d] + chunk[d] - 1) / chunk[d];
    hsize_t stored = 0;
    const H5::DataSpace all = ds.getSpace();  // every element selected (H5S_ALL is refused here)
    if (H5Dget_num_chunks(id, all.getId(), &stored) < 0)
      fail(path, "dataset '" + name + "' has a corrupt chunk index");
    if (stored < expected)
      fail(path, "dataset '" + name + "' has " + std::to_string(stored) + " of its " + std::to_string(expected) +
                     " chunks written; the rest would read as fill values");
  }
}

/// Opens `name` of the root group with every check above, then reads it as doubles
/// (row-major), checking its shape and type.
std::vector<double> read_matrix(H5::H5File& file, const std::string& path, const std::string& name, std::size_t cols,
                                Values values, std::size_t& rows_out) {
  H5::DSetAccPropList access;  // a link access list too: H5Lexists and H5Lget_info take it
  if (H5Pset_elink_cb(access.getId(), refuse_external_link, nullptr) < 0)
    fail(path, "cannot set up the HDF5 link access list");
  if (H5Lexists(file.getId(), name.c_str(), access.getId()) <= 0) fail(path, "missing dataset '" + name + "'");
  check_link(file.getId(), path, name, access.getId());
  H5::DataSet ds;
  try {
    ds = file.openDataSet(name, access);
  } catch (const H5::Exception& e) {
    fail(path, "dataset '" + name + "' cannot be opened (not a dataset, or corrupt): " + e.getDetailMsg());
  }
  check_storage_kind(ds, path, name);
  H5::DataSpace space = ds.getSpace();
  // The rank first: the extent is written into an array of that many entries.
  const int rank = space.getSimpleExtentNdims();
  if (rank < 1 || rank > 2)
    fail(path, "dataset '" + name + "' has rank " + std::to_string(rank) + ", expected 1 or 2 (Nx" +
                   std::to_string(cols) + ")");
  hsize_t dims[2] = {0, 0};
  space.getSimpleExtentDims(dims);
  const hsize_t got_cols = rank == 1 ? 1 : dims[1];
  if (got_cols != cols)
    fail(path, "dataset '" + name + "' has shape " + std::to_string(dims[0]) + "x" + std::to_string(got_cols) +
                   ", expected Nx" + std::to_string(cols));
  if (dims[0] > kMaxRows)
    fail(path, "dataset '" + name + "' has " + std::to_string(dims[0]) + " rows; at most " + std::to_string(kMaxRows) +
                   " are read");
  const H5T_class_t cls = ds.getTypeClass();
  const H5::DataType type = ds.getDataType();
  const std::size_t type_size = type.getSize();
  const bool enum_flags = cls == H5T_ENUM && type_size == 1;  // h5py stores numpy bool so
  const bool accepted = values == Values::kReal ? cls == H5T_FLOAT : cls == H5T_FLOAT || cls == H5T_INTEGER || enum_flags;
  if (!accepted)
    fail(path, "dataset '" + name + "' has type " + type_class_name(cls) + " (" + std::to_string(type_size) +
                   " bytes), expected " +
                   (values == Values::kReal ? "floating point" : "0/1 flags (bool, integer or floating point)"));
  // Numbers of the sizes numpy writes: libhdf5 1.10 converts a crafted 1 MB "float" by
  // reading past the chunk that holds it (in the library).
  const bool usual_size = cls == H5T_FLOAT ? type_size == 4 || type_size == 8
                                           : type_size == 1 || type_size == 2 || type_size == 4 || type_size == 8;
  if (!usual_size)
    fail(path, "dataset '" + name + "' has a " + std::to_string(type_size) + "-byte " + type_class_name(cls) +
                   " type; expected " + (cls == H5T_FLOAT ? "4 or 8 bytes" : "1, 2, 4 or 8 bytes"));
  check_written(ds, path, name, rank, dims);
  const std::size_t rows = static_cast<std::size_t>(dims[0]);
  std::vector<double> data(rows * cols);
  try {
    if (enum_flags) {
      std::vector<unsigned char> raw(rows * cols);
      ds.read(raw.data(), type);
      for (std::size_t i = 0; i < raw.size(); ++i) data[i] = raw[i];
    } else {
      ds.read(data.data(), H5::PredType::NATIVE_DOUBLE);
    }
  } catch (const H5::Exception& e) {
    fail(path, "dataset '" + name + "' cannot be read (truncated or corrupt): " + e.getDetailMsg());
  }
  rows_out = rows;
  return data;
}

/// The reader proper, for a file on disk and an in-memory image alike: `open` returns the
/// opened file, `path` names it in messages.
/// What the HDF5 library is asked for: the five datasets as doubles (row-major) and the
/// sampling rate, before any of it is made into a Trial.
struct BroadArrays {
  std::size_t rows = 0;
  double rate = 0.0;
  std::vector<double> gyr, acc, mag, quat, mov;
};

/// The HDF5 part of the reader: opens the file with `open` and reads the datasets and the
/// rate, checking shapes, storage and types (read_matrix). Throws InputError.
template <class Open>
BroadArrays read_broad_arrays(const std::string& path, Open open) {
  H5::Exception::dontPrint();
  BroadArrays a;
  try {
    H5::H5File file = open();
    std::size_t n_gyr = 0, n_acc = 0, n_mag = 0, n_quat = 0, n_mov = 0;
    a.gyr = read_matrix(file, path, "imu_gyr", 3, Values::kReal, n_gyr);
    a.acc = read_matrix(file, path, "imu_acc", 3, Values::kReal, n_acc);
    a.mag = read_matrix(file, path, "imu_mag", 3, Values::kReal, n_mag);
    a.quat = read_matrix(file, path, "opt_quat", 4, Values::kReal, n_quat);
    a.mov = read_matrix(file, path, "movement", 1, Values::kFlags, n_mov);
    for (auto [name, n] : {std::pair{"imu_acc", n_acc}, {"imu_mag", n_mag}, {"opt_quat", n_quat}, {"movement", n_mov}})
      if (n != n_gyr)
        fail(path, std::string("dataset '") + name + "' has " + std::to_string(n) + " rows but imu_gyr has " +
                       std::to_string(n_gyr));
    if (n_gyr == 0) fail(path, "datasets are empty");
    a.rows = n_gyr;

    if (!file.attrExists("sampling_rate")) fail(path, "missing attribute 'sampling_rate'");
    {
      // One number: its shape and class are checked before it is read into one double.
      H5::Attribute attr = file.openAttribute("sampling_rate");
      const hssize_t points = attr.getSpace().getSimpleExtentNpoints();
      if (points != 1)
        fail(path, "attribute 'sampling_rate' has " + std::to_string(points) + " elements, expected one number");
      const H5T_class_t cls = attr.getTypeClass();
      if (cls != H5T_FLOAT && cls != H5T_INTEGER) fail(path, "attribute 'sampling_rate' is not a number");
      attr.read(H5::PredType::NATIVE_DOUBLE, &a.rate);
    }
  } catch (const H5::Exception& e) {
    fail(path, "cannot read HDF5 file: " + e.getDetailMsg());
  }
  return a;
}

/// The Trial of what read_broad_arrays read: the rate and every value checked, reference
/// gaps bridged and excluded from evaluation. Plain C++ on checked sizes.
Trial make_broad_trial(const std::string& path, const BroadArrays& a) {
  const std::size_t n_gyr = a.rows;
  const double rate = a.rate;
  if (a.gyr.size() != 3 * n_gyr || a.acc.size() != 3 * n_gyr || a.mag.size() != 3 * n_gyr ||
      a.quat.size() != 4 * n_gyr || a.mov.size() != n_gyr)
    fail(path, "the HDF5 reader returned datasets of inconsistent sizes");
  const auto& gyr = a.gyr;
  const auto& acc = a.acc;
  const auto& mag = a.mag;
  const auto& quat = a.quat;
  const auto& mov = a.mov;
  Trial trial;
  trial.source = path;
  trial.name = std::filesystem::path(path).stem().string();
  {
    if (!std::isfinite(rate) || rate <= 0)
      fail(path, "attribute 'sampling_rate' = " + format_exact(rate) + " is not a positive rate");
    // The time stamps are i / rate. Below 1 / kLongestStepSeconds every step is a gap longer
    // than a filter integrates at once, which the CSV reader refuses too; above kHighestRateHz
    // no MARG sensor samples, and a rate such as 1e300 (steps of 1e-300 s) is a corrupt value.
    if (rate < 1.0 / kLongestStepSeconds || rate > kHighestRateHz)
      fail(path, "attribute 'sampling_rate' = " + format_exact(rate) + " Hz is outside " +
                     format_exact(1.0 / kLongestStepSeconds) + " to " + format_exact(kHighestRateHz) + " Hz");

    trial.sensor.imu_rate_hz = rate;
    trial.sensor.mag_rate_hz = rate;
    trial.sensor.has_mag = true;
    trial.sensor.mag_unit = "uT";
    trial.sensor.gyro_range_rad_s = 2000.0 * kRadPerDeg;  // myon aktos-t
    trial.samples.resize(n_gyr);
    trial.truth.resize(n_gyr);
    trial.eval.resize(n_gyr);
    Quat last_valid = Quat::Identity();
    bool any_valid = false;
    for (std::size_t i = 0; i < n_gyr; ++i) {
      auto& s = trial.samples[i];
      s.t = static_cast<double>(i) / rate;
      s.gyr = {gyr[3 * i], gyr[3 * i + 1], gyr[3 * i + 2]};
      s.acc = {acc[3 * i], acc[3 * i + 1], acc[3 * i + 2]};
      s.mag = {mag[3 * i], mag[3 * i + 1], mag[3 * i + 2]};
      s.mag_fresh = true;
      for (auto [name, v] : {std::pair{"imu_gyr", s.gyr}, {"imu_acc", s.acc}, {"imu_mag", s.mag}})
        if (!v.allFinite())
          fail(path, std::string("dataset '") + name + "' row " + std::to_string(i) + " is not finite");
      const Quat q(quat[4 * i], quat[4 * i + 1], quat[4 * i + 2], quat[4 * i + 3]);
      // BROAD marks a gap with NaN; an infinity is no gap but a corrupt value.
      if (q.coeffs().array().isInf().any())
        fail(path, "dataset 'opt_quat' row " + std::to_string(i) + " is infinite (a reference gap is NaN)");
      const double n = q.norm();
      const bool valid = std::isfinite(n);
      if (valid && std::abs(n - 1.0) > kTruthNormTolerance)
        fail(path, "dataset 'opt_quat' row " + std::to_string(i) + " has norm " + format_exact(n));
      if (valid) {
        last_valid = Quat(q.w() / n, q.x() / n, q.y() / n, q.z() / n);
        if (!any_valid)  // back-fill a leading gap with the first valid reference
          for (std::size_t j = 0; j < i; ++j) trial.truth[j] = last_valid;
        any_valid = true;
      }
      trial.truth[i] = last_valid;
      if (mov[i] != 0.0 && mov[i] != 1.0) fail(path, "dataset 'movement' row " + std::to_string(i) + " is not 0/1");
      trial.eval[i] = (valid && mov[i] != 0.0) ? 1 : 0;
    }
    if (!any_valid) fail(path, "dataset 'opt_quat' has no valid quaternion");
  }
  finish_sensor_description(trial, true);
  return trial;
}

/// The bytes of the regular file `path`, read from one descriptor: a FIFO, a device or a
/// directory is refused before it is opened (stat) and again once it is (fstat, in case
/// `path` changed between the two), and O_NONBLOCK keeps the open itself from waiting for a
/// FIFO's writer. libhdf5 is then given the bytes, never the path.
std::string read_regular_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) throw InputError(path + ": no such file");
    throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) throw InputError(path + ": is " + file_kind(st.st_mode) + ", not a regular file");
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::fstat(fd, &st) != 0) throw InputError(path + ": cannot stat: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw InputError(path + ": is " + file_kind(st.st_mode) + ", not a regular file");
  if (static_cast<std::uintmax_t>(st.st_size) > kMaxFileBytes)
    throw InputError(path + ": larger than " + std::to_string(kMaxFileBytes) + " bytes (not a BROAD trial?)");
  std::string bytes(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  while (true) {
    if (got == bytes.size()) {  // the file may have grown since fstat: read on, within the bound
      if (bytes.size() >= kMaxFileBytes)
        throw InputError(path + ": larger than " + std::to_string(kMaxFileBytes) + " bytes (not a BROAD trial?)");
      bytes.resize(std::min(kMaxFileBytes, bytes.size() + (std::size_t{1} << 16)));
    }
    const ssize_t n = ::read(fd, bytes.data() + got, bytes.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(path + ": read error: " + std::strerror(errno));
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  bytes.resize(got);
  return bytes;
}

/// Opens `size` bytes at `data` as an HDF5 file in memory.
H5::H5File open_image(const void* data, std::size_t size) {
  H5::FileAccPropList access;
  access.setCore(64 * 1024, false);  // the core driver: in memory, never written back
  // The image is copied into the property list, so the caller's bytes are only read.
  if (H5Pset_file_image(access.getId(), const_cast<void*>(data), size) < 0)
    throw H5::FileIException("H5Pset_file_image", "cannot use the HDF5 image");
  // The name libhdf5 sees: its core driver refuses one that exists on disk even with an
  // image given, and takes two open files of one name for the same file. Nothing can exist
  // below /dev/null, and the counter makes each name new; messages name `where`.
  static std::atomic<unsigned long> images{0};
  const std::string name = "/dev/null/afckf-hdf5-image-" + std::to_string(++images);
  return H5::H5File(name, H5F_ACC_RDONLY, H5::FileCreatPropList::DEFAULT, access);
}

bool write_all(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

template <class T>
void append_pod(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

/// read_broad_arrays in a child process, whose answer comes back through a pipe: 'A', the
/// rows, the rate and the five arrays, or 'E' and the refusal's message. libhdf5 1.10 has
/// memory errors on crafted metadata (a fuzzer finds out-of-bounds reads and null
/// dereferences inside H5Dread, H5Aexists and its B-trees), which no check before the call
/// can rule out; in the child such a crash ends the child only, and the parent reports it
/// as a refused file. The parent never calls libhdf5 here, so the child's copy of it is in
/// the state of a fresh process whatever other threads do.
BroadArrays read_broad_arrays_isolated(const std::string& path, const std::string& bytes) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw Error(path + ": cannot make a pipe to read it: " + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw Error(path + ": cannot start a process to read it: " + std::strerror(err));
  }
  if (pid == 0) {  // the child: read, answer, and end without running the parent's exit code
    ::close(fds[0]);
    std::string out;
    try {
      const BroadArrays a = read_broad_arrays(path, [&] { return open_image(bytes.data(), bytes.size()); });
      out.reserve(1 + 2 * sizeof(std::uint64_t) + 14 * sizeof(double) * a.rows);
      out += 'A';
      append_pod(out, static_cast<std::uint64_t>(a.rows));
      append_pod(out, a.rate);
      for (const auto* v : {&a.gyr, &a.acc, &a.mag, &a.quat, &a.mov})
        out.append(reinterpret_cast<const char*>(v->data()), v->size() * sizeof(double));
    } catch (const std::exception& e) {
      out = std::string("E") + e.what();
    } catch (...) {
      out = "E" + path + ": unknown error in the HDF5 reader";
    }
    ::_exit(write_all(fds[1], out.data(), out.size()) ? 0 : 3);
  }
  ::close(fds[1]);
  // At most kMaxRows rows of 14 numbers and the header; a longer answer is not ours.
  const std::size_t max_bytes = 1 + 2 * sizeof(std::uint64_t) + 14 * sizeof(double) * kMaxRows + 65536;
  std::string in;
  char buf[1 << 16];
  bool too_long = false;
  for (;;) {
    const ssize_t r = ::read(fds[0], buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    if (in.size() + static_cast<std::size_t>(r) > max_bytes) {
      too_long = true;
      break;
    }
    in.append(buf, static_cast<std::size_t>(r));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status))
    fail(path, std::string("the HDF5 library crashed reading it (") + strsignal(WTERMSIG(status)) +
                   "): a corrupt or crafted file");
  if (too_long || !WIFEXITED(status) || WEXITSTATUS(status) != 0 || in.empty())
    fail(path, "the HDF5 reader's process ended without an answer");
  if (in[0] == 'E') throw InputError(in.substr(1));
  BroadArrays a;
  std::uint64_t rows = 0;
  const std::size_t header = 1 + sizeof rows + sizeof a.rate;
  if (in[0] != 'A' || in.size() < header) fail(path, "the HDF5 reader's answer is malformed");
  std::memcpy(&rows, in.data() + 1, sizeof rows);
  std::memcpy(&a.rate, in.data() + 1 + sizeof rows, sizeof a.rate);
  if (rows > kMaxRows || in.size() != header + 14 * sizeof(double) * rows)
    fail(path, "the HDF5 reader's answer is malformed");
  a.rows = static_cast<std::size_t>(rows);
  const char* p = in.data() + header;
  for (auto [v, cols] : {std::pair{&a.gyr, 3}, {&a.acc, 3}, {&a.mag, 3}, {&a.quat, 4}, {&a.mov, 1}}) {
    v->resize(a.rows * static_cast<std::size_t>(cols));
    std::memcpy(v->data(), p, v->size() * sizeof(double));
    p += v->size() * sizeof(double);
  }
  return a;
}

}  // namespace

Trial read_broad_hdf5(const std::string& path) {
  const std::string bytes = read_regular_file(path);
  if (bytes.empty()) throw InputError(path + ": empty HDF5 image");
  return make_broad_trial(path, read_broad_arrays_isolated(path, bytes));
}

Trial read_broad_hdf5_image(const void* data, std::size_t size, const std::string& where) {
  if (data == nullptr || size == 0) throw InputError(where + ": empty HDF5 image");
  return make_broad_trial(where, read_broad_arrays(where, [&] { return open_image(data, size); }));
}

}  // namespace afckf
