// afckf_fuzz_broad_regressions OUTDIR: writes small synthetic trials in BROAD's layout
// (imu_gyr, imu_acc, imu_mag N×3, opt_quat N×4, movement N, attribute sampling_rate) into
// OUTDIR: one well-formed trial and variants of it built the way a hostile or careless file
// would be — raw storage in another file, links to other files, a virtual dataset, a dataset
// never written, implausible rates, wrong types, non-finite and huge values. ctest replays
// them through fuzz_broad_hdf5 (replay_main.cpp) on every build; scripts/fuzz.sh adds them
// to that target's seeds. The numbers are made up here, so no recorded data enter the tree.
// HDF5's C API throughout, so a failure is a message and exit code 1.
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace {

constexpr hsize_t kRows = 8;

[[noreturn]] void die(const std::string& what) {
  std::fprintf(stderr, "afckf_fuzz_broad_regressions: %s\n", what.c_str());
  std::exit(1);
}

void check(herr_t status, const std::string& what) {
  if (status < 0) die(what);
}

/// A slow turn about z, gravity up, a field pointing north and down.
std::vector<double> column_values(const std::string& name, hsize_t cols) {
  std::vector<double> v(kRows * cols, 0.0);
  for (hsize_t r = 0; r < kRows; ++r) {
    double* row = v.data() + r * cols;
    if (name == "imu_gyr") row[2] = 0.01 * static_cast<double>(r);
    if (name == "imu_acc") row[2] = 9.81;
    if (name == "imu_mag") row[1] = 20.0, row[2] = -40.0;
    if (name == "opt_quat") row[0] = 1.0;
    if (name == "movement") row[0] = 1.0;  // evaluated, as BROAD marks its moving phases
  }
  return v;
}

/// How one dataset of a variant is made; the default writes it whole, contiguous, as doubles.
struct Variant {
  std::string file;
  std::function<void(hid_t file, const std::string& name, hsize_t cols, std::vector<double>& values)> dataset;
  double rate_hz = 286.0;
};

void write_plain(hid_t f, const std::string& name, hsize_t cols, const std::vector<double>& values,
                 hid_t create = H5P_DEFAULT) {
  const hsize_t dims[2] = {kRows, cols};
  const hid_t space = H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr);
  const hid_t ds = H5Dcreate2(f, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, create, H5P_DEFAULT);
  if (ds < 0) die("cannot create " + name);
  check(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "cannot write " + name);
  H5Dclose(ds);
  H5Sclose(space);
}

void write_variant(const std::string& dir, const Variant& v) {
  const std::string path = dir + "/" + v.file;
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) die("cannot create " + path);
  for (const auto& [name, cols] : {std::pair<std::string, hsize_t>{"imu_gyr", 3}, {"imu_acc", 3}, {"imu_mag", 3},
                                   {"opt_quat", 4}, {"movement", 1}}) {
    std::vector<double> values = column_values(name, cols);
    if (v.dataset)
      v.dataset(f, name, cols, values);
    else
      write_plain(f, name, cols, values);
  }
  const hid_t scalar = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(f, "sampling_rate", H5T_IEEE_F64LE, scalar, H5P_DEFAULT, H5P_DEFAULT);
  check(H5Awrite(attr, H5T_NATIVE_DOUBLE, &v.rate_hz), "cannot write sampling_rate");
  H5Aclose(attr);
  H5Sclose(scalar);
  check(H5Fclose(f), "cannot close " + path);
}

/// Writes `name` as the variant says when it is `target`, plainly otherwise.
template <class Make>
Variant only(std::string file, std::string target, Make make) {
  return {std::move(file), [target, make](hid_t f, const std::string& name, hsize_t cols, std::vector<double>& values) {
            if (name == target)
              make(f, name, cols, values);
            else
              write_plain(f, name, cols, values);
          }};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) die("usage: afckf_fuzz_broad_regressions OUTDIR");
  const std::string dir = argv[1];
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) die("cannot create " + dir + ": " + ec.message());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Variant> variants;
  variants.push_back({"valid.hdf5", nullptr});
  // Rates that make a filter's step or a filter design leave its range.
  variants.push_back({"rate_half_hz.hdf5", nullptr, 0.5});
  variants.push_back({"rate_tiny.hdf5", nullptr, 1e-300});
  variants.push_back({"rate_huge.hdf5", nullptr, 1e300});
  // Values: a huge gyro sample, Inf in the reference, Inf in the magnetometer.
  variants.push_back(only("huge_gyro.hdf5", "imu_gyr", [](hid_t f, const std::string& n, hsize_t c, auto& v) {
    v[3] = 1e300;
    write_plain(f, n, c, v);
  }));
  variants.push_back(only("inf_quat.hdf5", "opt_quat", [inf](hid_t f, const std::string& n, hsize_t c, auto& v) {
    v[4] = inf;
    write_plain(f, n, c, v);
  }));
  variants.push_back(only("inf_mag.hdf5", "imu_mag", [inf](hid_t f, const std::string& n, hsize_t c, auto& v) {
    v[5] = -inf;
    write_plain(f, n, c, v);
  }));
  // A boolean (8-bit enum) gyro, as h5py writes numpy bools.
  variants.push_back(only("bool_gyr.hdf5", "imu_gyr", [](hid_t f, const std::string& n, hsize_t c, auto&) {
    const hid_t type = H5Tenum_create(H5T_NATIVE_INT8);
    signed char no = 0, yes = 1;
    H5Tenum_insert(type, "FALSE", &no);
    H5Tenum_insert(type, "TRUE", &yes);
    const hsize_t dims[2] = {kRows, c};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t ds = H5Dcreate2(f, n.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<signed char> ones(kRows * c, 1);
    check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ones.data()), "cannot write bool " + n);
    H5Dclose(ds);
    H5Sclose(space);
    H5Tclose(type);
  }));
  // Raw storage in another file: /etc/passwd, which every system has.
  variants.push_back(only("external_storage.hdf5", "imu_gyr", [](hid_t f, const std::string& n, hsize_t c, auto&) {
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    check(H5Pset_external(create, "/etc/passwd", 0, kRows * c * sizeof(double)), "H5Pset_external");
    const hsize_t dims[2] = {kRows, c};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t ds = H5Dcreate2(f, n.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, create, H5P_DEFAULT);
    if (ds < 0) die("cannot create external " + n);
    H5Dclose(ds);
    H5Sclose(space);
    H5Pclose(create);
  }));
  // A link to a dataset of another file (which need not exist).
  variants.push_back(only("external_link.hdf5", "imu_acc", [](hid_t f, const std::string& n, hsize_t, auto&) {
    check(H5Lcreate_external("donor.hdf5", n.c_str(), f, n.c_str(), H5P_DEFAULT, H5P_DEFAULT), "external link");
  }));
  // A soft link to a name that is not there, and one that points at another dataset.
  variants.push_back(only("dangling_soft_link.hdf5", "imu_mag", [](hid_t f, const std::string& n, hsize_t, auto&) {
    check(H5Lcreate_soft("/nowhere", f, n.c_str(), H5P_DEFAULT, H5P_DEFAULT), "soft link");
  }));
  // A virtual dataset whose source is another file.
  variants.push_back(only("virtual_dataset.hdf5", "opt_quat", [](hid_t f, const std::string& n, hsize_t c, auto&) {
    const hsize_t dims[2] = {kRows, c};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    check(H5Pset_virtual(create, space, "donor.hdf5", n.c_str(), space), "H5Pset_virtual");
    const hid_t ds = H5Dcreate2(f, n.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, create, H5P_DEFAULT);
    if (ds < 0) die("cannot create virtual " + n);
    H5Dclose(ds);
    H5Pclose(create);
    H5Sclose(space);
  }));
  // A chunked dataset created but never written: it reads as its fill value.
  variants.push_back(only("unwritten_chunked.hdf5", "imu_gyr", [](hid_t f, const std::string& n, hsize_t c, auto&) {
    const hsize_t dims[2] = {kRows, c};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
    check(H5Pset_chunk(create, 2, dims), "H5Pset_chunk");
    const hid_t ds = H5Dcreate2(f, n.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, create, H5P_DEFAULT);
    if (ds < 0) die("cannot create chunked " + n);
    H5Dclose(ds);
    H5Pclose(create);
    H5Sclose(space);
  }));
  for (const Variant& v : variants) write_variant(dir, v);
  std::printf("afckf_fuzz_broad_regressions: %zu files in %s\n", variants.size(), dir.c_str());
  return 0;
}
