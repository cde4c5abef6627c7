// BROAD HDF5 reader: real trials when present, and defects on files made here.
#include <H5Cpp.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <functional>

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
