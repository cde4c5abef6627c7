// BROAD HDF5 trials as published (Laidig, Caruso, Cereatti, Seel, "BROAD — A Benchmark for Robust Inertial Orientation
// Estimation", Data 6(7) 72, 2021): datasets imu_gyr (N×3, rad/s), imu_acc (N×3, m/s²), imu_mag (N×3, µT), opt_quat
// (N×4, w x y z, IMU → ENU), movement (N, bool), attribute sampling_rate (Hz).
//
// The optical reference has gaps (NaN quaternions while markers are occluded): those
// samples keep the last valid reference and are excluded from evaluation (eval = 0), as
// the benchmark ignores them. Every other defect is an error naming file and dataset.
#include <H5Cpp.h>

#include <atomic>
#include <cmath>
#include <filesystem>

#include "afckf/core/params.hpp"
#include "afckf/core/text.hpp"
#include "afckf/io/trial.hpp"

namespace afckf {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw InputError(path + ": " + what); }

/// The most rows a dataset may have: BROAD's trials have about 10⁵ (at 286 Hz); 10⁷ is
/// nearly 3 h at 1 kHz and still fits in memory with every dataset read whole, while a
/// crafted extent (a chunked dataset claims 2⁴⁰ rows without storing them) is refused before
/// anything is allocated for it.
constexpr hsize_t kMaxRows = 10'000'000;

/// Reads a 1-D or 2-D numeric dataset as doubles (row-major), checking its shape.
std::vector<double> read_matrix(H5::H5File& file, const std::string& path, const std::string& name, std::size_t cols,
                                std::size_t& rows_out) {
  if (!H5Lexists(file.getId(), name.c_str(), H5P_DEFAULT)) fail(path, "missing dataset '" + name + "'");
  H5::DataSet ds = file.openDataSet(name);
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
  const std::size_t rows = static_cast<std::size_t>(dims[0]);
  std::vector<double> data(rows * cols);
  const H5T_class_t cls = ds.getTypeClass();
  try {
    if (cls == H5T_FLOAT || cls == H5T_INTEGER) {
      ds.read(data.data(), H5::PredType::NATIVE_DOUBLE);
    } else if (cls == H5T_ENUM) {  // h5py stores numpy bool as an 8-bit enum
      H5::DataType type = ds.getDataType();
      if (type.getSize() != 1) fail(path, "dataset '" + name + "' has an unsupported enum type");
      std::vector<unsigned char> raw(rows * cols);
      ds.read(raw.data(), type);
      for (std::size_t i = 0; i < raw.size(); ++i) data[i] = raw[i];
    } else {
      fail(path, "dataset '" + name + "' is not numeric");
    }
  } catch (const H5::Exception& e) {
    fail(path, "dataset '" + name + "' cannot be read (truncated or corrupt): " + e.getDetailMsg());
  }
  rows_out = rows;
  return data;
}

/// The reader proper, for a file on disk and an in-memory image alike: `open` returns the
/// opened file, `path` names it in messages.
template <class Open>
Trial read_broad(const std::string& path, Open open) {
  H5::Exception::dontPrint();
  Trial trial;
  trial.source = path;
  trial.name = std::filesystem::path(path).stem().string();
  try {
    H5::H5File file = open();
    std::size_t n_gyr = 0, n_acc = 0, n_mag = 0, n_quat = 0, n_mov = 0;
    const auto gyr = read_matrix(file, path, "imu_gyr", 3, n_gyr);
    const auto acc = read_matrix(file, path, "imu_acc", 3, n_acc);
    const auto mag = read_matrix(file, path, "imu_mag", 3, n_mag);
    const auto quat = read_matrix(file, path, "opt_quat", 4, n_quat);
    const auto mov = read_matrix(file, path, "movement", 1, n_mov);
    for (auto [name, n] : {std::pair{"imu_acc", n_acc}, {"imu_mag", n_mag}, {"opt_quat", n_quat}, {"movement", n_mov}})
      if (n != n_gyr)
        fail(path, std::string("dataset '") + name + "' has " + std::to_string(n) + " rows but imu_gyr has " +
                       std::to_string(n_gyr));
    if (n_gyr == 0) fail(path, "datasets are empty");

    double rate = 0.0;
    if (!file.attrExists("sampling_rate")) fail(path, "missing attribute 'sampling_rate'");
    {
      // One number: its shape and class are checked before it is read into one double.
      H5::Attribute attr = file.openAttribute("sampling_rate");
      const hssize_t points = attr.getSpace().getSimpleExtentNpoints();
      if (points != 1)
        fail(path, "attribute 'sampling_rate' has " + std::to_string(points) + " elements, expected one number");
      const H5T_class_t cls = attr.getTypeClass();
      if (cls != H5T_FLOAT && cls != H5T_INTEGER) fail(path, "attribute 'sampling_rate' is not a number");
      attr.read(H5::PredType::NATIVE_DOUBLE, &rate);
    }
    if (!std::isfinite(rate) || rate <= 0)
      fail(path, "attribute 'sampling_rate' = " + format_exact(rate) + " is not a positive rate");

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
  } catch (const H5::Exception& e) {
    fail(path, "cannot read HDF5 file: " + e.getDetailMsg());
  }
  finish_sensor_description(trial, true);
  return trial;
}

}  // namespace

Trial read_broad_hdf5(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": no such file");
  return read_broad(path, [&] { return H5::H5File(path, H5F_ACC_RDONLY); });
}

Trial read_broad_hdf5_image(const void* data, std::size_t size, const std::string& where) {
  if (data == nullptr || size == 0) throw InputError(where + ": empty HDF5 image");
  return read_broad(where, [&] {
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
  });
}

}  // namespace afckf
