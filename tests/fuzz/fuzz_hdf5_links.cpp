// Fuzz target: the BROAD HDF5 reader (read_broad_hdf5_image) on files that reach beyond
// themselves. The input is not an image but a small program: which HDF5 features each of the
// five datasets and the sampling_rate attribute are made with — soft, hard and external
// links, external raw storage, virtual datasets, chunking and filters (one that is gone when
// the file is read), compact storage, storage never written, other types, a group in a
// dataset's place, special values — applied to a valid trial built with libhdf5 (in memory,
// written out on close to a scratch file beside the canary). Its bytes are then read as an
// image, and:
//
// - every outcome is an accepted trial of consistent sizes or a documented refusal;
// - what must be refused is: an external link, external storage or a virtual dataset in
//   the place of a dataset the reader reads, a soft link out of the trial's datasets,
//   storage never (fully) written, a filter the library lacks, a sensor or reference
//   dataset that is not floating point, an infinite reference, a missing dataset;
// - no other file is touched: every external reference names a canary, a FIFO no one
//   writes to, so that opening it for reading blocks and libFuzzer reports a timeout; a
//   descriptor left open on it (a cache of linked files) is a finding too.
//
// Program layout (missing bytes read as 0, so every input is a program):
//   byte 0: file flags (see Flags), then per dataset (imu_gyr, imu_acc, imu_mag, opt_quat,
//   movement) 4 bytes: form (see Form), parameter, value tweak, tweak position.
#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "afckf/io/trial.hpp"
#include "fuzz_support.hpp"

namespace {

constexpr hsize_t kRows = 8;
constexpr const char* kNames[] = {"imu_gyr", "imu_acc", "imu_mag", "opt_quat", "movement"};
constexpr hsize_t kCols[] = {3, 3, 3, 4, 1};
/// A filter registered while the file is built and unregistered before it is read (LZF's
/// number: h5py's LZF is a plugin libhdf5 does not ship).
constexpr H5Z_filter_t kGoneFilter = 32000;

enum Flags : unsigned {
  kLatestFormat = 1u << 0,   // superblock 3, new-style groups, links and attributes
  kHiddenGroup = 1u << 1,    // /hidden/x, an 8×3 dataset links may point at
  kRateShift = 2,            // bits 2–4: the form of sampling_rate (see write_rate)
  kManyAttributes = 1u << 5, // ten more root attributes: dense attribute storage
  kExtraExternal = 1u << 6,  // /extra, an external link to the canary no one reads
  kExtraVirtual = 1u << 7,   // /extra_vds, a virtual dataset from the canary no one reads
};

enum Form : unsigned {
  kContiguous, kChunked, kCompact, kExternalStorage, kVirtual, kExternalLink, kSoftLink, kHardLink, kMissing,
  kOtherType, kUnwritten, kGroup, kForms
};

/// A folder of this process's own: the canary, a FIFO, and the scratch file the trials are
/// built in. Made once per process, in $TMPDIR (fuzz.sh gives the target one it empties
/// afterwards: a fork-mode child stopped at the time limit never runs its atexit).
struct Scratch {
  std::string folder, canary, build;
};
const Scratch& scratch() {
  static const Scratch paths = [] {
    std::string dir = (std::filesystem::temp_directory_path() / "afckf-fuzz-canary-XXXXXX").string();
    if (::mkdtemp(dir.data()) == nullptr) afckf::fuzz::broken("cannot make the canary's folder");
    Scratch p{dir, dir + "/canary.hdf5", dir + "/build.hdf5"};
    if (::mkfifo(p.canary.c_str(), 0600) != 0) afckf::fuzz::broken("cannot make the canary FIFO");
    std::atexit([] {
      ::unlink(scratch().canary.c_str());
      ::unlink(scratch().build.c_str());
      ::rmdir(scratch().folder.c_str());
    });
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // libhdf5's error stacks: not ours to print
    return p;
  }();
  return paths;
}
const std::string& canary() { return scratch().canary; }

/// Whether this process holds a descriptor on the canary (libhdf5 keeps linked files open
/// in its external file cache; opening the FIFO read-write would not block).
bool canary_open() {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/fd", ec)) {
    std::error_code link_ec;
    if (std::filesystem::read_symlink(entry.path(), link_ec).string() == canary()) return true;
  }
  return false;
}

struct Program {
  const std::uint8_t* data;
  std::size_t size;
  std::size_t at = 0;
  unsigned next() { return at < size ? data[at++] : 0u; }
};

std::size_t identity_filter(unsigned, std::size_t, const unsigned[], std::size_t nbytes, std::size_t*, void**) {
  return nbytes;
}

/// The valid values of dataset `d`, row-major.
std::vector<double> valid_values(int d) {
  std::vector<double> v(kRows * kCols[d], 0.0);
  for (hsize_t i = 0; i < kRows; ++i) {
    double* row = v.data() + i * kCols[d];
    switch (d) {
      case 0: row[0] = 0.01 * static_cast<double>(i); break;
      case 1: row[2] = 9.81; break;
      case 2: row[0] = 20.0; row[2] = -40.0; break;
      case 3: row[0] = 1.0; break;
      default: row[0] = 1.0;
    }
  }
  return v;
}

/// The value the tweak byte selects (0: none), and whether it makes the trial invalid.
double tweak_value(unsigned tweak, bool& invalid) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const double values[] = {0.0, std::nan(""), inf, -inf, 2.0, -0.0, 1e300, 0.5};
  invalid = (tweak & 7u) == 2 || (tweak & 7u) == 3;  // an infinity is never a valid value
  return values[tweak & 7u];
}

hid_t space_of(int d, const hsize_t* rows = nullptr) {
  const hsize_t dims[2] = {rows ? *rows : kRows, kCols[d]};
  return H5Screate_simple(kCols[d] == 1 ? 1 : 2, dims, nullptr);
}

void write_rate(hid_t file, unsigned form) {
  const hid_t scalar = H5Screate(H5S_SCALAR);
  auto put = [&](hid_t type, hid_t space, const void* value) {
    const hid_t attr = H5Acreate2(file, "sampling_rate", type, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(attr, type, value);
    H5Aclose(attr);
  };
  const double rate = 100.0, nan = std::nan(""), negative = -1.0;
  const int integer = 100;
  const float single = 286.0f;
  switch (form) {
    case 0: put(H5T_NATIVE_DOUBLE, scalar, &rate); break;
    case 1: put(H5T_NATIVE_INT, scalar, &integer); break;
    case 2: {
      const hsize_t two = 2;
      const hid_t pair = H5Screate_simple(1, &two, nullptr);
      const double rates[2] = {100.0, 200.0};
      put(H5T_NATIVE_DOUBLE, pair, rates);
      H5Sclose(pair);
      break;
    }
    case 3: {
      const hid_t text = H5Tcopy(H5T_C_S1);
      H5Tset_size(text, 4);
      put(text, scalar, "100!");
      H5Tclose(text);
      break;
    }
    case 4: break;  // missing
    case 5: put(H5T_NATIVE_DOUBLE, scalar, &nan); break;
    case 6: put(H5T_NATIVE_DOUBLE, scalar, &negative); break;
    default: put(H5T_NATIVE_FLOAT, scalar, &single);
  }
  H5Sclose(scalar);
}

/// A BROAD trial as `program` says, as an image. The results of its steps are not checked: a
/// step that fails leaves a file for the reader to judge. `must_refuse` is set when the
/// reader may not accept the file, `gone_filter` when kGoneFilter was registered for it.
std::vector<unsigned char> build(Program& program, bool& must_refuse, bool& gone_filter) {
  const unsigned flags = program.next();
  const std::string& fifo = canary();
  const hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  // In memory, written out on close: an image taken of the open file (H5Fget_file_image)
  // has, from the 1.8 format on, a superblock checksum libhdf5 1.10 then refuses.
  H5Pset_fapl_core(access, 64 * 1024, 1);
  if (flags & kLatestFormat) H5Pset_libver_bounds(access, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  const hid_t file = H5Fcreate(scratch().build.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access);
  H5Pclose(access);
  if (file < 0) afckf::fuzz::broken("cannot create the scratch HDF5 file");

  if (flags & kHiddenGroup) {
    const hid_t group = H5Gcreate2(file, "hidden", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t space = space_of(0);
    const hid_t ds = H5Dcreate2(group, "x", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const std::vector<double> values = valid_values(0);
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    H5Dclose(ds);
    H5Sclose(space);
    H5Gclose(group);
  }
  const unsigned rate_form = (flags >> kRateShift) & 7u;
  write_rate(file, rate_form);
  if (rate_form != 0 && rate_form != 1 && rate_form != 7) must_refuse = true;
  if (flags & kManyAttributes)
    for (int i = 0; i < 10; ++i) {
      const hid_t scalar = H5Screate(H5S_SCALAR);
      const hid_t attr = H5Acreate2(file, ("note_" + std::to_string(i)).c_str(), H5T_NATIVE_INT, scalar, H5P_DEFAULT,
                                    H5P_DEFAULT);
      H5Awrite(attr, H5T_NATIVE_INT, &i);
      H5Aclose(attr);
      H5Sclose(scalar);
    }
  if (flags & kExtraExternal) H5Lcreate_external(fifo.c_str(), "/imu_gyr", file, "extra", H5P_DEFAULT, H5P_DEFAULT);
  if (flags & kExtraVirtual) {
    const hid_t space = space_of(0);
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_virtual(create, space, fifo.c_str(), "/imu_gyr", space);
    H5Dclose(H5Dcreate2(file, "extra_vds", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, create, H5P_DEFAULT));
    H5Pclose(create);
    H5Sclose(space);
  }

  for (int d = 0; d < 5; ++d) {
    const char* dataset = kNames[d];
    const unsigned form = program.next() % kForms, param = program.next(), tweak = program.next(),
                   position = program.next();
    const bool sensor = d < 4;  // real numbers; movement holds flags
    std::vector<double> values = valid_values(d);
    bool invalid_value = false;
    const double special = tweak_value(tweak, invalid_value);
    const std::size_t tweaked = position % values.size();
    if ((tweak & 7u) != 0) values[tweaked] = special;
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    hid_t type = H5T_NATIVE_DOUBLE;
    bool write = true, created = false;
    switch (form) {
      case kContiguous: break;
      case kChunked: {
        const hsize_t chunk[2] = {1 + param % kRows, kCols[d]};
        H5Pset_chunk(create, kCols[d] == 1 ? 1 : 2, chunk);
        if (param & 0x08) H5Pset_deflate(create, 1 + (param >> 4) % 9);
        if (param & 0x10) H5Pset_shuffle(create);
        if (param & 0x20) H5Pset_fletcher32(create);
        if ((param & 0x40) && !gone_filter) {
          const H5Z_class2_t filter{H5Z_CLASS_T_VERS, kGoneFilter, 1, 1, "lzf", nullptr, nullptr, identity_filter};
          if (H5Zregister(&filter) >= 0) gone_filter = true;
        }
        if (param & 0x40) {
          H5Pset_filter(create, kGoneFilter, H5Z_FLAG_MANDATORY, 0, nullptr);
          must_refuse = true;
        }
        break;
      }
      case kCompact: H5Pset_layout(create, H5D_COMPACT); break;
      case kExternalStorage:
        H5Pset_external(create, (param & 1) ? "canary.hdf5" : fifo.c_str(), 0, kRows * kCols[d] * 8);
        write = false;  // writing would open the canary here
        must_refuse = true;
        break;
      case kVirtual: {
        const char* source_file = (param & 1) ? "." : fifo.c_str();
        const char* source = (param & 2) ? "/hidden/x" : dataset;
        if (param & 4) {  // unlimited: libhdf5 opens the sources to learn the extent
          const hsize_t dims[2] = {0, kCols[d]}, max[2] = {H5S_UNLIMITED, kCols[d]};
          const hsize_t start[2] = {0, 0}, stride[2] = {1, 1}, count[2] = {H5S_UNLIMITED, 1}, block[2] = {1, kCols[d]};
          const hid_t space = H5Screate_simple(kCols[d] == 1 ? 1 : 2, dims, max);
          H5Sselect_hyperslab(space, H5S_SELECT_SET, start, stride, count, block);
          H5Pset_virtual(create, space, source_file, source, space);
          H5Dclose(H5Dcreate2(file, dataset, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, create, H5P_DEFAULT));
          H5Sclose(space);
          created = true;
        } else {
          const hid_t space = space_of(d);
          H5Pset_virtual(create, space, source_file, source, space);
          H5Sclose(space);
        }
        write = false;
        must_refuse = true;
        break;
      }
      case kExternalLink:
        H5Lcreate_external((param & 1) ? "canary.hdf5" : fifo.c_str(), (param & 2) ? "/hidden/x" : dataset, file,
                              dataset, H5P_DEFAULT, H5P_DEFAULT);
        must_refuse = true;
        break;
      case kSoftLink: {
        const std::string target = param % 4 == 0   ? std::string("/") + kNames[(d + 1) % 5]
                                   : param % 4 == 1 ? std::string("/hidden/x")
                                   : param % 4 == 2 ? std::string("/nowhere")
                                                    : std::string(dataset);
        H5Lcreate_soft(target.c_str(), file, dataset, H5P_DEFAULT, H5P_DEFAULT);
        if (param % 4 != 0) must_refuse = true;
        break;
      }
      case kHardLink:
        if (H5Lcreate_hard(file, "/hidden/x", file, dataset, H5P_DEFAULT, H5P_DEFAULT) < 0 || kCols[d] != 3)
          must_refuse = true;  // no /hidden/x, or not of this dataset's shape
        break;
      case kMissing: must_refuse = true; break;
      case kOtherType:
        type = param % 4 == 0 ? H5T_NATIVE_INT : param % 4 == 1 ? H5T_NATIVE_FLOAT : H5T_NATIVE_UCHAR;
        if (sensor && param % 4 != 1) must_refuse = true;
        break;
      case kUnwritten:
        if (param & 1) {
          const hsize_t chunk[2] = {1 + (param >> 1) % kRows, kCols[d]};
          H5Pset_chunk(create, kCols[d] == 1 ? 1 : 2, chunk);
        }
        write = false;
        must_refuse = true;
        break;
      default:  // kGroup
        H5Gclose(H5Gcreate2(file, dataset, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
        must_refuse = true;
    }
    if (!created && form != kExternalLink && form != kSoftLink && form != kHardLink && form != kMissing &&
        form != kGroup) {
      const hid_t space = space_of(d);
      const hid_t ds = H5Dcreate2(file, dataset, type, space, H5P_DEFAULT, create, H5P_DEFAULT);
      if (ds < 0) must_refuse = true;  // e.g. a compact dataset too large: then it is missing
      if (ds >= 0 && write) {
        // Written partly when a chunked dataset's parameter says so (bit 7): its first row.
        hsize_t rows = kRows;
        if (form == kChunked && (param & 0x80)) {
          rows = 1;
          if (1 + param % kRows < kRows) must_refuse = true;  // more than one chunk: some unwritten
        }
        // An infinity written into a sensor or reference dataset (as doubles or floats).
        const bool real_type = type == H5T_NATIVE_DOUBLE || type == H5T_NATIVE_FLOAT;
        if (invalid_value && sensor && real_type && tweaked < rows * kCols[d]) must_refuse = true;
        const hid_t memory = space_of(d, &rows);
        const hid_t file_space = H5Dget_space(ds);
        const hsize_t start[2] = {0, 0}, count[2] = {rows, kCols[d]};
        H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr);
        if (H5Dwrite(ds, H5T_NATIVE_DOUBLE, memory, file_space, H5P_DEFAULT, values.data()) < 0) must_refuse = true;
        H5Sclose(file_space);
        H5Sclose(memory);
      }
      if (ds >= 0) H5Dclose(ds);
      H5Sclose(space);
    }
    H5Pclose(create);
  }
  if (H5Fclose(file) < 0) afckf::fuzz::broken("cannot close the scratch HDF5 file");
  std::ifstream in(scratch().build, std::ios::binary);
  std::vector<unsigned char> image((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (image.empty()) afckf::fuzz::broken("the scratch HDF5 file is empty");
  return image;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  canary();  // made, and libhdf5's error printing off, before the first HDF5 call
  Program program{data, size};
  bool must_refuse = false, gone_filter = false;
  const std::vector<unsigned char> image = build(program, must_refuse, gone_filter);
  if (gone_filter && H5Zunregister(kGoneFilter) < 0) afckf::fuzz::broken("cannot unregister the test filter");
  bool accepted = false;
  afckf::fuzz::run_refusing_documented([&] {
    const afckf::Trial trial = afckf::read_broad_hdf5_image(image.data(), image.size(), "fuzz.hdf5");
    if (trial.samples.size() != kRows || trial.truth.size() != kRows || trial.eval.size() != kRows)
      afckf::fuzz::broken("an accepted trial has sizes other than the file's");
    for (const afckf::Quat& q : trial.truth)
      if (!q.coeffs().allFinite()) afckf::fuzz::broken("an accepted trial has a non-finite reference");
    accepted = true;
  });
  if (accepted && must_refuse) afckf::fuzz::broken("a trial that must be refused was accepted");
  if (canary_open()) afckf::fuzz::broken("a descriptor on the canary is open: another file was read");
  struct stat st {};
  if (::lstat(canary().c_str(), &st) != 0 || !S_ISFIFO(st.st_mode)) afckf::fuzz::broken("the canary was replaced");
  return 0;
}
