// BROAD HDF5 reader: real trials when present, and defects on files made here.
#include <H5Cpp.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <set>
#include <thread>
#include <tuple>

#include "afckf/core/io.hpp"
#include "afckf/io/trial.hpp"
#include "test_support.hpp"

using namespace afckf;

namespace {

void write_dataset(H5::H5File& f, const std::string& name, const std::vector<double>& data, hsize_t rows,
                   hsize_t cols) {
  hsize_t dims[2] = {rows, cols};
  H5::DataSpace space(cols == 1 ? 1 : 2, dims);
  auto ds = f.createDataSet(name, H5::PredType::NATIVE_DOUBLE, space);
  ds.write(data.data(), H5::PredType::NATIVE_DOUBLE);
}

/// A small BROAD-like file; `skip` names a dataset to leave out, `short_rows` one to truncate.
std::string make_file(const std::filesystem::path& dir, const std::string& skip, const std::string& short_rows,
                      bool nan_quat = false) {
  const auto path = (dir / ("t_" + skip + short_rows + (nan_quat ? "nan" : "") + ".hdf5")).string();
  H5::H5File f(path, H5F_ACC_TRUNC);
  const hsize_t n = 10;
  auto rows = [&](const std::string& name) { return name == short_rows ? n - 3 : n; };
  std::vector<double> v3(3 * n, 0.0), q(4 * n, 0.0), mov(n, 1.0);
  for (hsize_t i = 0; i < n; ++i) {
    q[4 * i] = 1.0;
    v3[3 * i + 2] = 9.81;
  }
  if (nan_quat) q[4 * 2] = q[4 * 2 + 1] = std::nan("");
  for (const std::string name : {"imu_gyr", "imu_acc", "imu_mag"})
    if (name != skip) write_dataset(f, name, v3, rows(name), 3);
  if (skip != "opt_quat") write_dataset(f, "opt_quat", q, rows("opt_quat"), 4);
  if (skip != "movement") write_dataset(f, "movement", mov, rows("movement"), 1);
  if (skip != "sampling_rate") {
    double rate = 100.0;
    auto attr = f.createAttribute("sampling_rate", H5::PredType::NATIVE_DOUBLE, H5::DataSpace());
    attr.write(H5::PredType::NATIVE_DOUBLE, &rate);
  }
  return path;
}

/// A dataset of `rows` × `cols` doubles written with HDF5's C API (`create`: its layout).
void put(hid_t loc, const char* name, const std::vector<double>& data, hsize_t rows, hsize_t cols,
         hid_t create = H5P_DEFAULT) {
  const hsize_t dims[2] = {rows, cols};
  const hid_t space = H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr);
  const hid_t ds = H5Dcreate2(loc, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, create, H5P_DEFAULT);
  REQUIRE(ds >= 0);
  REQUIRE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) >= 0);
  H5Dclose(ds);
  H5Sclose(space);
}

/// Dataset imu_gyr of doubles over `space` with creation list `create` (a layout under test),
/// created and never written; closes all three handles.
void create_unwritten_gyr(hid_t f, hid_t space, hid_t create) {
  const hid_t ds = H5Dcreate2(f, "imu_gyr", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, create, H5P_DEFAULT);
  REQUIRE(ds >= 0);
  H5Dclose(ds);
  H5Pclose(create);
  H5Sclose(space);
}

constexpr hsize_t kRows = 10;
/// The values of a valid 10-row trial: IMU rows (0, 0, 9.81), identity quaternions, moving.
std::vector<double> imu_rows() {
  std::vector<double> v(3 * kRows, 0.0);
  for (hsize_t i = 0; i < kRows; ++i) v[3 * i + 2] = 9.81;
  return v;
}
std::vector<double> quat_rows() {
  std::vector<double> q(4 * kRows, 0.0);
  for (hsize_t i = 0; i < kRows; ++i) q[4 * i] = 1.0;
  return q;
}

/// A valid 10-row BROAD-like file made with the C API, except for the datasets named in
/// `own`: `make` creates those (or links in their place) in the open file.
std::string crafted_file(const std::filesystem::path& dir, const std::string& stem, const std::set<std::string>& own,
                         const std::function<void(hid_t)>& make) {
  const std::string path = (dir / (stem + ".hdf5")).string();
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  REQUIRE(f >= 0);
  for (const char* name : {"imu_gyr", "imu_acc", "imu_mag"})
    if (!own.count(name)) put(f, name, imu_rows(), kRows, 3);
  if (!own.count("opt_quat")) put(f, "opt_quat", quat_rows(), kRows, 4);
  if (!own.count("movement")) put(f, "movement", std::vector<double>(kRows, 1.0), kRows, 1);
  const double rate = 100.0;
  const hid_t scalar = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(f, "sampling_rate", H5T_NATIVE_DOUBLE, scalar, H5P_DEFAULT, H5P_DEFAULT);
  REQUIRE(H5Awrite(attr, H5T_NATIVE_DOUBLE, &rate) >= 0);
  H5Aclose(attr);
  H5Sclose(scalar);
  make(f);
  REQUIRE(H5Fclose(f) >= 0);
  return path;
}

/// A file whose imu_gyr is an external link to `target`'s imu_gyr.
std::string external_link_file(const std::filesystem::path& dir, const std::string& stem, const std::string& target) {
  return crafted_file(dir, stem, {"imu_gyr"}, [&](hid_t f) {
    REQUIRE(H5Lcreate_external(target.c_str(), "/imu_gyr", f, "imu_gyr", H5P_DEFAULT, H5P_DEFAULT) >= 0);
  });
}

/// An imu_gyr of 10×3 doubles, contiguous or chunked in chunks of `chunk_rows` rows, created
/// and then written only in its first `written_rows` rows.
void partly_written_gyr(hid_t f, hsize_t chunk_rows, hsize_t written_rows) {
  const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
  if (chunk_rows > 0) {
    const hsize_t chunk[2] = {chunk_rows, 3};
    REQUIRE(H5Pset_chunk(create, 2, chunk) >= 0);
  }
  const hsize_t dims[2] = {kRows, 3};
  const hid_t space = H5Screate_simple(2, dims, nullptr);
  const hid_t ds = H5Dcreate2(f, "imu_gyr", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, create, H5P_DEFAULT);
  REQUIRE(ds >= 0);
  if (written_rows > 0) {
    const hsize_t start[2] = {0, 0}, count[2] = {written_rows, 3};
    REQUIRE(H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr) >= 0);
    const hid_t memory = H5Screate_simple(2, count, nullptr);
    const std::vector<double> rows(3 * written_rows, 0.01);
    REQUIRE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, rows.data()) >= 0);
    H5Sclose(memory);
  }
  H5Dclose(ds);
  H5Sclose(space);
  H5Pclose(create);
}

/// A filter of the tests' own, registered only while a file using it is written: the
/// identity, under LZF's number and name (h5py's LZF is a plugin libhdf5 does not ship).
std::size_t identity_filter(unsigned, std::size_t, const unsigned[], std::size_t nbytes, std::size_t*, void**) {
  return nbytes;
}

}  // namespace

TEST_CASE("BROAD reader loads a published trial", "[io][broad]") {
  if (!test::require_broad_data({"02_undisturbed_slow_rotation_B"})) return;
  const std::string path = test::broad_trial("02_undisturbed_slow_rotation_B");
  const Trial t = read_trial(path);
  CHECK(t.name == "02_undisturbed_slow_rotation_B");
  CHECK(t.size() > 10000);
  CHECK(t.has_truth());
  CHECK(t.sensor.has_mag);
  CHECK(t.sensor.imu_rate_hz == Approx(285.714).epsilon(1e-3));
  CHECK(t.sensor.field_norm > 20.0);
  CHECK(t.sensor.field_norm < 80.0);
  std::size_t evaluated = 0;
  for (std::size_t i = 0; i < t.size(); ++i) evaluated += t.evaluated(i);
  CHECK(evaluated > t.size() / 2);
  CHECK(evaluated < t.size());  // the rest phase at the start is not evaluated
  // At rest at the start the accelerometer reads about 1 g.
  CHECK(t.samples[0].acc.norm() == Approx(9.81).epsilon(0.02));
}

TEST_CASE("BROAD reader rejects missing and truncated datasets", "[io][broad]") {
  const auto dir = test::scratch_dir("broad");
  CHECK(read_trial(make_file(dir, "", "")).size() == 10);
  CHECK_THROWS_WITH(read_trial(make_file(dir, "imu_mag", "")), Catch::Contains("missing dataset 'imu_mag'"));
  CHECK_THROWS_WITH(read_trial(make_file(dir, "movement", "")), Catch::Contains("missing dataset 'movement'"));
  CHECK_THROWS_WITH(read_trial(make_file(dir, "", "opt_quat")),
                    Catch::Contains("'opt_quat' has 7 rows but imu_gyr has 10"));
  CHECK_THROWS_WITH(read_trial(make_file(dir, "sampling_rate", "")), Catch::Contains("sampling_rate"));
  CHECK_THROWS_WITH(read_trial((dir / "absent.hdf5").string()), Catch::Contains("no such file"));
  // A file cut short on disk.
  const auto good = make_file(dir, "", "");
  const auto cut = (dir / "cut.hdf5").string();
  std::filesystem::copy_file(good, cut);
  std::filesystem::resize_file(cut, std::filesystem::file_size(cut) / 2);
  CHECK_THROWS_WITH(read_trial(cut), Catch::Contains(cut));
  std::filesystem::remove_all(dir);
}

TEST_CASE("BROAD reader excludes reference gaps from evaluation", "[io][broad]") {
  const auto dir = test::scratch_dir("broad_gap");
  const Trial t = read_trial(make_file(dir, "", "", true));
  CHECK(t.eval[2] == 0);
  CHECK(t.eval[1] == 1);
  CHECK(t.truth[2].coeffs().allFinite());
  std::filesystem::remove_all(dir);
}

TEST_CASE("BROAD reader refuses crafted shapes before reading: high rank, huge extent, a non-scalar rate",
          "[io][broad]") {
  const auto dir = test::scratch_dir("broad_crafted");
  // A file whose imu_gyr (read first) or sampling_rate is replaced by `make`; the rest valid.
  auto crafted = [&](const std::string& stem, const std::function<void(H5::H5File&)>& make, bool plain_gyr,
                     bool plain_rate) {
    const std::string path = (dir / (stem + ".hdf5")).string();
    H5::H5File f(path, H5F_ACC_TRUNC);
    const hsize_t n = 10;
    std::vector<double> v3(3 * n, 0.0), q(4 * n, 0.0), mov(n, 1.0);
    for (hsize_t i = 0; i < n; ++i) q[4 * i] = 1.0;
    if (plain_gyr) write_dataset(f, "imu_gyr", v3, n, 3);
    write_dataset(f, "imu_acc", v3, n, 3);
    write_dataset(f, "imu_mag", v3, n, 3);
    write_dataset(f, "opt_quat", q, n, 4);
    write_dataset(f, "movement", mov, n, 1);
    if (plain_rate) {
      const double rate = 100.0;
      f.createAttribute("sampling_rate", H5::PredType::NATIVE_DOUBLE, H5::DataSpace())
          .write(H5::PredType::NATIVE_DOUBLE, &rate);
    }
    make(f);
    return path;
  };
  for (const int rank : {3, 5}) {
    // A rank-3 or rank-5 imu_gyr: its extent must not be written into a 2-entry array.
    const std::string path = crafted(
        "rank" + std::to_string(rank),
        [rank](H5::H5File& f) {
          std::vector<hsize_t> dims(static_cast<std::size_t>(rank), 2);
          dims[0] = 10;
          f.createDataSet("imu_gyr", H5::PredType::NATIVE_DOUBLE, H5::DataSpace(rank, dims.data()));
        },
        false, true);
    CHECK_THROWS_WITH(read_trial(path),
                      Catch::Contains(path) && Catch::Contains("'imu_gyr' has rank " + std::to_string(rank)));
  }
  {
    // A chunked imu_gyr claiming 2⁴⁰ × 3 without storing it: refused by size, not bad_alloc.
    const std::string path = crafted(
        "huge",
        [](H5::H5File& f) {
          const hsize_t dims[2] = {hsize_t{1} << 40, 3}, chunk[2] = {1024, 3};
          H5::DSetCreatPropList props;
          props.setChunk(2, chunk);
          f.createDataSet("imu_gyr", H5::PredType::NATIVE_DOUBLE, H5::DataSpace(2, dims), props);
        },
        false, true);
    CHECK_THROWS_WITH(read_trial(path), Catch::Contains(path) && Catch::Contains("1099511627776 rows; at most"));
  }
  {
    // A sampling_rate of 64 elements: not read into one double.
    const std::string path = crafted(
        "rate64",
        [](H5::H5File& f) {
          const hsize_t n = 64;
          std::vector<double> rates(n, 100.0);
          f.createAttribute("sampling_rate", H5::PredType::NATIVE_DOUBLE, H5::DataSpace(1, &n))
              .write(H5::PredType::NATIVE_DOUBLE, rates.data());
        },
        true, false);
    CHECK_THROWS_WITH(read_trial(path), Catch::Contains(path) && Catch::Contains("'sampling_rate' has 64 elements"));
  }
  {
    // A sampling_rate that is a string.
    const std::string path = crafted(
        "rate_string",
        [](H5::H5File& f) {
          const H5::StrType type(H5::PredType::C_S1, 8);
          f.createAttribute("sampling_rate", type, H5::DataSpace()).write(type, std::string("100 Hz!!"));
        },
        true, false);
    CHECK_THROWS_WITH(read_trial(path), Catch::Contains(path) && Catch::Contains("'sampling_rate' is not a number"));
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("BROAD reader reads an in-memory image as it reads the file", "[io][broad]") {
  const auto dir = test::scratch_dir("broad_image");
  const std::string path = make_file(dir, "", "", true);
  const std::string bytes = read_file(path);
  const Trial from_file = read_trial(path);
  const Trial from_image = read_broad_hdf5_image(bytes.data(), bytes.size(), path);
  CHECK(from_image.name == from_file.name);
  CHECK(from_image.source == path);
  REQUIRE(from_image.size() == from_file.size());
  for (std::size_t i = 0; i < from_file.size(); ++i) {
    CHECK(from_image.samples[i].acc == from_file.samples[i].acc);
    CHECK(from_image.truth[i].coeffs() == from_file.truth[i].coeffs());
    CHECK(from_image.eval[i] == from_file.eval[i]);
  }
  CHECK(from_image.sensor.imu_rate_hz == from_file.sensor.imu_rate_hz);
  // The same checks, with the name given: a missing dataset, an image cut short, no image.
  const std::string no_mag = read_file(make_file(dir, "imu_mag", ""));
  CHECK_THROWS_AS(read_broad_hdf5_image(no_mag.data(), no_mag.size(), "mem.hdf5"), InputError);
  CHECK_THROWS_WITH(read_broad_hdf5_image(no_mag.data(), no_mag.size(), "mem.hdf5"),
                    Catch::Contains("mem.hdf5: missing dataset 'imu_mag'"));
  CHECK_THROWS_WITH(read_broad_hdf5_image(bytes.data(), bytes.size() / 2, "half.hdf5"), Catch::Contains("half.hdf5"));
  CHECK_THROWS_WITH(read_broad_hdf5_image(bytes.data(), 0, "none.hdf5"), Catch::Contains("none.hdf5: empty"));
  const std::string text = "t,gyr_x\n";
  CHECK_THROWS_AS(read_broad_hdf5_image(text.data(), text.size(), "text.hdf5"), InputError);
  std::filesystem::remove_all(dir);
}

TEST_CASE("BROAD reader reads only the given file: external links and storage, virtual datasets and soft links "
          "out of the trial's datasets are refused",
          "[io][broad][hostile]") {
  namespace fs = std::filesystem;
  const auto dir = test::scratch_dir("broad_other_files");
  const std::string donor = (dir / "donor.hdf5").string();
  fs::copy_file(make_file(dir, "", ""), donor);
  // Raw bytes any file could hold: 30 doubles of 0.5 rad/s.
  const std::string secret = (dir / "secret.bin").string();
  {
    const std::vector<double> bytes(3 * kRows, 0.5);
    std::ofstream(secret, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(8 * bytes.size()));
  }
  // Each is refused by name, from the file and from its image in memory alike.
  const auto refused = [](const std::string& path, const std::string& why) {
    INFO(path << ": " << why);
    CHECK_THROWS_WITH(read_trial(path), Catch::Contains(path + ": dataset 'imu_gyr' ") && Catch::Contains(why));
    const std::string bytes = read_file(path);
    CHECK_THROWS_WITH(read_broad_hdf5_image(bytes.data(), bytes.size(), "mem.hdf5"),
                      Catch::Contains("mem.hdf5: dataset 'imu_gyr' ") && Catch::Contains(why));
  };
  refused(external_link_file(dir, "elink", donor), "is an external link to '/imu_gyr' in '" + donor + "'");
  refused(crafted_file(dir, "efile", {"imu_gyr"},
                       [&](hid_t f) {
                         const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
                         REQUIRE(H5Pset_external(create, secret.c_str(), 0, 8 * 3 * kRows) >= 0);
                         const hsize_t dims[2] = {kRows, 3};
                         const hid_t space = H5Screate_simple(2, dims, nullptr);
                         create_unwritten_gyr(f, space, create);
                       }),
          "stores its values in external file '" + secret + "'");
  refused(crafted_file(dir, "vds", {"imu_gyr"},
                       [&](hid_t f) {
                         const hsize_t dims[2] = {kRows, 3};
                         const hid_t space = H5Screate_simple(2, dims, nullptr);
                         const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
                         REQUIRE(H5Pset_virtual(create, space, donor.c_str(), "/imu_gyr", space) >= 0);
                         create_unwritten_gyr(f, space, create);
                       }),
          "is a virtual dataset");
  refused(crafted_file(dir, "soft_out", {"imu_gyr"},
                       [&](hid_t f) {
                         const hid_t group = H5Gcreate2(f, "hidden", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
                         put(group, "gyr", std::vector<double>(3 * kRows, 0.5), kRows, 3);
                         H5Gclose(group);
                         REQUIRE(H5Lcreate_soft("/hidden/gyr", f, "imu_gyr", H5P_DEFAULT, H5P_DEFAULT) >= 0);
                       }),
          "is a soft link to '/hidden/gyr'");
  // What stays allowed: a soft link to another dataset of the trial (imu_mag to imu_acc).
  const Trial aliased = read_trial(crafted_file(dir, "soft_in", {"imu_mag"}, [](hid_t f) {
    REQUIRE(H5Lcreate_soft("/imu_acc", f, "imu_mag", H5P_DEFAULT, H5P_DEFAULT) >= 0);
  }));
  REQUIRE(aliased.size() == kRows);
  CHECK(aliased.samples[4].mag == aliased.samples[4].acc);
  // The donor was only ever named, never read: still the file it was.
  CHECK(read_trial(donor).size() == kRows);
  fs::remove_all(dir);
}

TEST_CASE("BROAD reader reads only regular files: a FIFO, a directory and a device are refused before reading, and "
          "a FIFO named by a virtual dataset is never opened",
          "[io][broad][hostile]") {
  const auto dir = test::scratch_dir("broad_not_regular");
  const std::string fifo = (dir / "fifo.hdf5").string();
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  // A reader that opened the FIFO would wait for a writer for ever: this thread plays one
  // for 5 s (a non-blocking open for writing succeeds only while a reader waits), so a
  // regression fails here instead of hanging the suite.
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int i = 0; i < 100 && !done; ++i) {
      const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
      if (fd >= 0) ::close(fd);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  CHECK_THROWS_WITH(read_trial(fifo), Catch::Contains(fifo + ": is a fifo, not a regular file"));
  // A virtual imu_gyr of unlimited extent mapped from the FIFO: libhdf5 opens the source to
  // learn the extent, so the layout must be refused before the extent is asked for.
  const std::string unlimited = crafted_file(dir, "vds_fifo", {"imu_gyr"}, [&](hid_t f) {
    const hsize_t dims[2] = {0, 3}, max[2] = {H5S_UNLIMITED, 3};
    const hsize_t start[2] = {0, 0}, stride[2] = {1, 1}, count[2] = {H5S_UNLIMITED, 1}, block[2] = {1, 3};
    const hid_t space = H5Screate_simple(2, dims, max);
    REQUIRE(H5Sselect_hyperslab(space, H5S_SELECT_SET, start, stride, count, block) >= 0);
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    REQUIRE(H5Pset_virtual(create, space, fifo.c_str(), "/imu_gyr", space) >= 0);
    create_unwritten_gyr(f, space, create);
  });
  CHECK_THROWS_WITH(read_trial(unlimited), Catch::Contains(unlimited + ": dataset 'imu_gyr' is a virtual dataset"));
  done = true;
  writer.join();
  const std::string folder = (dir / "folder.hdf5").string();
  std::filesystem::create_directories(folder);
  CHECK_THROWS_WITH(read_trial(folder), Catch::Contains(folder + ": is a directory, not a regular file"));
  CHECK_THROWS_WITH(read_broad_hdf5("/dev/zero"), Catch::Contains("/dev/zero: is a character device"));
  // A symbolic link to a trial is read as the trial.
  const std::string link = (dir / "link.hdf5").string();
  std::filesystem::create_symlink(make_file(dir, "", ""), link);
  CHECK(read_trial(link).size() == kRows);
  std::filesystem::remove_all(dir);
}

TEST_CASE("BROAD reader refuses a dataset created but never (fully) written instead of reading fill values",
          "[io][broad][hostile]") {
  const auto dir = test::scratch_dir("broad_unwritten");
  const auto gyr = [&](const std::string& stem, hsize_t chunk_rows, hsize_t written_rows) {
    return crafted_file(dir, stem, {"imu_gyr"}, [=](hid_t f) { partly_written_gyr(f, chunk_rows, written_rows); });
  };
  const std::string unwritten = gyr("chunked_unwritten", 5, 0);
  CHECK_THROWS_WITH(read_trial(unwritten),
                    Catch::Contains(unwritten + ": dataset 'imu_gyr' has 0 of its 2 chunks written"));
  const std::string half = gyr("chunked_half", 5, 5);
  CHECK_THROWS_WITH(read_trial(half), Catch::Contains(half + ": dataset 'imu_gyr' has 1 of its 2 chunks written"));
  const std::string contiguous = gyr("contiguous_unwritten", 0, 0);
  CHECK_THROWS_WITH(read_trial(contiguous),
                    Catch::Contains(contiguous + ": dataset 'imu_gyr' was never written (no storage allocated)"));
  // Chunks of 2²² × 3 doubles (96 MiB) for 10 rows: not allocated to read them.
  const std::string huge_chunks = crafted_file(dir, "huge_chunks", {"imu_gyr"}, [](hid_t f) {
    const hsize_t dims[2] = {kRows, 3}, max[2] = {H5S_UNLIMITED, 3}, chunk[2] = {hsize_t{1} << 22, 3};
    const hid_t space = H5Screate_simple(2, dims, max);
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    REQUIRE(H5Pset_chunk(create, 2, chunk) >= 0);
    create_unwritten_gyr(f, space, create);
  });
  CHECK_THROWS_WITH(read_trial(huge_chunks), Catch::Contains(huge_chunks + ": dataset 'imu_gyr' has chunks of "
                                                                           "4194304x3 values, over 67108864 bytes"));
  // Compact storage whose stored size (the layout message's) is cut from 240 to 16 bytes.
  const std::string compact = crafted_file(dir, "compact", {"imu_gyr"}, [](hid_t f) {
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    REQUIRE(H5Pset_layout(create, H5D_COMPACT) >= 0);
    put(f, "imu_gyr", std::vector<double>(3 * kRows, 0.01), kRows, 3, create);
    H5Pclose(create);
  });
  CHECK(read_trial(compact).samples[9].gyr == Vec3(0.01, 0.01, 0.01));
  {
    std::string bytes = read_file(compact);
    // The layout message: version 3, class 0 (compact), size 240 (little-endian), the values.
    double first = 0.01;
    std::string pattern("\x03\x00\xf0\x00", 4);
    pattern.append(reinterpret_cast<const char*>(&first), sizeof first);
    const auto at = bytes.find(pattern);
    REQUIRE(at != std::string::npos);
    REQUIRE(bytes.find(pattern, at + 1) == std::string::npos);
    bytes[at + 2] = '\x10';
    const std::string cut = (dir / "compact_cut.hdf5").string();
    std::ofstream(cut, std::ios::binary) << bytes;
    CHECK_THROWS_WITH(read_trial(cut), Catch::Contains(cut + ": dataset 'imu_gyr' has 16 bytes of compact storage for "
                                                             "240 bytes of values"));
  }
  // Written whole, in one chunk or two, and contiguous: read, with the rows written.
  for (const auto& [stem, chunk_rows] : {std::pair{"chunked_one", hsize_t{10}}, {"chunked_two", 5}, {"contiguous", 0}}) {
    const Trial t = read_trial(gyr(stem, chunk_rows, kRows));
    REQUIRE(t.size() == kRows);
    CHECK(t.samples[9].gyr == Vec3(0.01, 0.01, 0.01));
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("BROAD reader names the dataset it cannot open, a filter it lacks, a type that is not real numbers, and "
          "refuses an infinite reference",
          "[io][broad][hostile]") {
  const auto dir = test::scratch_dir("broad_named");
  // imu_acc a group: "H5Dopen2 failed" named no dataset.
  const std::string group = crafted_file(dir, "group", {"imu_acc"}, [](hid_t f) {
    H5Gclose(H5Gcreate2(f, "imu_acc", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  });
  CHECK_THROWS_WITH(read_trial(group), Catch::Contains(group + ": dataset 'imu_acc' cannot be opened"));

  // A filter registered while writing and gone when reading: LZF's number unless a plugin
  // really provides LZF here, then one of the numbers HDF5 keeps for tests.
  const H5Z_filter_t id = H5Zfilter_avail(32000) > 0 ? 300 : 32000;
  const H5Z_class2_t filter{H5Z_CLASS_T_VERS, id, 1, 1, "lzf", nullptr, nullptr, identity_filter};
  REQUIRE(H5Zregister(&filter) >= 0);
  const std::string lzf = crafted_file(dir, "lzf", {"imu_gyr"}, [id](hid_t f) {
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    const hsize_t chunk[2] = {kRows, 3};
    REQUIRE(H5Pset_chunk(create, 2, chunk) >= 0);
    REQUIRE(H5Pset_filter(create, id, H5Z_FLAG_MANDATORY, 0, nullptr) >= 0);
    put(f, "imu_gyr", imu_rows(), kRows, 3, create);
    H5Pclose(create);
  });
  REQUIRE(H5Zunregister(id) >= 0);
  CHECK_THROWS_WITH(read_trial(lzf), Catch::Contains(lzf + ": dataset 'imu_gyr' is stored with HDF5 filter " +
                                                     std::to_string(id) + " ('lzf'), which this HDF5 library does "
                                                                          "not have"));

  // A bool (h5py: an 8-bit enum) imu_gyr and an integer imu_acc: not rates of 0/1 rad/s.
  const std::string boolean = crafted_file(dir, "bool", {"imu_gyr"}, [](hid_t f) {
    const hid_t type = H5Tenum_create(H5T_NATIVE_SCHAR);
    signed char no = 0, yes = 1;
    H5Tenum_insert(type, "FALSE", &no);
    H5Tenum_insert(type, "TRUE", &yes);
    const hsize_t dims[2] = {kRows, 3};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t ds = H5Dcreate2(f, "imu_gyr", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const std::vector<signed char> ones(3 * kRows, 1);
    REQUIRE(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ones.data()) >= 0);
    H5Dclose(ds);
    H5Sclose(space);
    H5Tclose(type);
  });
  CHECK_THROWS_WITH(read_trial(boolean),
                    Catch::Contains(boolean + ": dataset 'imu_gyr' has type enum (h5py's bool) (1 bytes), expected "
                                              "floating point"));
  const auto integer_file = [&](const std::string& name) {
    return crafted_file(dir, "int_" + name, {name}, [&](hid_t f) {
      const hsize_t cols = name == "opt_quat" ? hsize_t{4} : name == "movement" ? hsize_t{1} : hsize_t{3};
      const hsize_t dims[2] = {kRows, cols};
      const hid_t space = H5Screate_simple(name == "movement" ? 1 : 2, dims, nullptr);
      const hid_t ds = H5Dcreate2(f, name.c_str(), H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      std::vector<int> values(kRows * dims[1], 0);
      for (hsize_t i = 0; i < kRows; ++i) values[i * dims[1]] = 1;  // unit quaternions, moving
      REQUIRE(H5Dwrite(ds, H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0);
      H5Dclose(ds);
      H5Sclose(space);
    });
  };
  for (const std::string name : {"imu_acc", "imu_mag", "opt_quat"}) {
    const std::string path = integer_file(name);
    CHECK_THROWS_WITH(read_trial(path), Catch::Contains(path + ": dataset '" + name +
                                                        "' has type integer (4 bytes), expected floating point"));
  }
  CHECK(read_trial(integer_file("movement")).size() == kRows);  // flags may be integers
  // A floating-point type of 1 MB per number (libhdf5 read past the chunk converting it);
  // float32 stays allowed.
  for (const std::size_t size : {std::size_t{4}, std::size_t{1} << 20}) {
    const std::string path = crafted_file(dir, "float" + std::to_string(size), {"imu_gyr"}, [size](hid_t f) {
      const hid_t type = H5Tcopy(size == 4 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE);
      if (size != 4) REQUIRE(H5Tset_size(type, size) >= 0);
      const hsize_t dims[2] = {kRows, 3};
      const hid_t space = H5Screate_simple(2, dims, nullptr);
      const hid_t ds = H5Dcreate2(f, "imu_gyr", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      REQUIRE(ds >= 0);
      const std::vector<double> zeros(3 * kRows, 0.0);  // (libhdf5 does not convert to 1 MB numbers)
      if (size == 4) REQUIRE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data()) >= 0);
      H5Dclose(ds);
      H5Sclose(space);
      H5Tclose(type);
    });
    if (size == 4)
      CHECK(read_trial(path).size() == kRows);
    else
      CHECK_THROWS_WITH(read_trial(path), Catch::Contains(path + ": dataset 'imu_gyr' has a 1048576-byte floating "
                                                                 "point type; expected 4 or 8 bytes"));
  }

  // opt_quat: NaN is a gap, an infinity is corrupt.
  for (const auto& [row, column, value] : {std::tuple{3, 0, std::numeric_limits<double>::infinity()},
                                          {5, 3, -std::numeric_limits<double>::infinity()}}) {
    std::vector<double> q = quat_rows();
    q[static_cast<std::size_t>(4 * row + column)] = value;
    const std::string path = crafted_file(dir, "inf" + std::to_string(row), {"opt_quat"}, [&](hid_t f) {
      put(f, "opt_quat", q, kRows, 4);
    });
    CHECK_THROWS_WITH(read_trial(path), Catch::Contains(path + ": dataset 'opt_quat' row " + std::to_string(row) +
                                                        " is infinite (a reference gap is NaN)"));
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("afckf eval --data LINKER --out DONOR: LINKER's external link to DONOR is refused and DONOR left whole",
          "[io][broad][hostile][cli]") {
  const auto dir = test::scratch_dir("broad_cli_link");
  const std::string donor = (dir / "donor.hdf5").string();
  std::filesystem::copy_file(make_file(dir, "", ""), donor);
  const std::string before = test::file_text(donor);
  const std::string linker = external_link_file(dir, "linker", donor);
  const test::CliRun r = test::run_cli("eval --data " + linker + " --filter gyro --out " + donor);
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK_THAT(r.out, Catch::Contains("afckf eval: error: " + linker + ": dataset 'imu_gyr' is an external link"));
  CHECK(test::file_text(donor) == before);
  std::filesystem::remove_all(dir);
}

TEST_CASE("BROAD reader refuses a sampling_rate whose steps no filter integrates: below 1 Hz, above 1 MHz",
          "[io][broad][hostile]") {
  // 0.5 Hz and 1e-300 Hz (steps of 2 s and 1e300 s) were read as they were and drove vqf's
  // filter design to NaN; 1e300 Hz gives steps of 1e-300 s. The time stamps are i / rate.
  const auto dir = test::scratch_dir("broad_rate_bounds");
  auto with_rate = [&](const std::string& stem, double rate) {
    return crafted_file(dir, stem, {}, [rate](hid_t f) {
      REQUIRE(H5Adelete(f, "sampling_rate") >= 0);
      const hid_t scalar = H5Screate(H5S_SCALAR);
      const hid_t attr = H5Acreate2(f, "sampling_rate", H5T_NATIVE_DOUBLE, scalar, H5P_DEFAULT, H5P_DEFAULT);
      REQUIRE(H5Awrite(attr, H5T_NATIVE_DOUBLE, &rate) >= 0);
      H5Aclose(attr);
      H5Sclose(scalar);
    });
  };
  for (const double rate : {0.5, 1e-300, 0.999, 1.0000001e6, 1e300}) {
    const std::string path = with_rate("rate", rate);
    INFO(rate);
    CHECK_THROWS_WITH(read_trial(path), Catch::Contains(path) && Catch::Contains("'sampling_rate'") &&
                                            Catch::Contains("is outside 1 to 1e+06 Hz"));
  }
  // The bounds themselves are rates a recording may have.
  for (const double rate : {1.0, 286.0, 1e6}) {
    INFO(rate);
    const Trial t = read_trial(with_rate("rate", rate));
    CHECK(t.sensor.imu_rate_hz == rate);
    // The file holds no stamps: i / rate, which the edges' one rule (finite, increasing)
    // accepts at every rate the reader takes.
    REQUIRE(t.size() >= 2);
    for (std::size_t i = 0; i < t.size(); ++i) {
      CHECK(t.samples[i].t == static_cast<double>(i) / rate);
      CHECK(time_stamp_problem(t.samples[i].t, i > 0 ? t.samples[i - 1].t : std::nan("")).empty());
    }
  }
  std::filesystem::remove_all(dir);
}
