// afckf_fuzz_broad_seed IN.hdf5 OUT.hdf5 ROWS LAYOUT: writes the first ROWS rows of a BROAD
// trial's datasets (imu_gyr, imu_acc, imu_mag, opt_quat, movement, with their file types)
// and its sampling_rate attribute into a small HDF5 file, a seed for fuzz_broad_hdf5: the
// published files (a few MB each) are far too large as fuzzer inputs. LAYOUT is
//   chunked     chunked and compressed as the original (one chunk, its filters)
//   contiguous  contiguous, uncompressed: the numbers themselves lie in the image
//   latest      contiguous, in the newest file format (superblock 3, checksummed headers)
// HDF5's C API throughout, so a failure is a message and exit code 1, not an exception.
#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

[[noreturn]] void die(const std::string& what) {
  std::fprintf(stderr, "afckf_fuzz_broad_seed: %s\n", what.c_str());
  std::exit(1);
}

void copy_rows(hid_t in, hid_t out, const char* name, hsize_t rows, const std::string& layout) {
  const hid_t src = H5Dopen2(in, name, H5P_DEFAULT);
  if (src < 0) die(std::string("no dataset ") + name);
  const hid_t type = H5Dget_type(src);
  const hid_t space = H5Dget_space(src);
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 1 || rank > 2) die(std::string(name) + ": rank is not 1 or 2");
  hsize_t dims[2] = {0, 1};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  const hsize_t n = std::min(rows, dims[0]);
  const hsize_t cols = rank == 2 ? dims[1] : 1;

  // The first n rows, in the file's own type (no conversion: the seed keeps its bytes).
  const hsize_t start[2] = {0, 0}, count[2] = {n, cols};
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
  const hid_t memory = H5Screate_simple(rank, count, nullptr);
  std::vector<unsigned char> bytes(n * cols * H5Tget_size(type));
  if (H5Dread(src, type, memory, space, H5P_DEFAULT, bytes.data()) < 0) die(std::string("cannot read ") + name);

  hid_t create = H5P_DEFAULT;
  if (layout == "chunked") {
    create = H5Dget_create_plist(src);
    if (H5Pget_layout(create) == H5D_CHUNKED) H5Pset_chunk(create, rank, count);
  }
  const hid_t dst = H5Dcreate2(out, name, type, memory, H5P_DEFAULT, create, H5P_DEFAULT);
  if (dst < 0 || H5Dwrite(dst, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()) < 0)
    die(std::string("cannot write ") + name);
  H5Dclose(dst);
  if (create != H5P_DEFAULT) H5Pclose(create);
  H5Sclose(memory);
  H5Sclose(space);
  H5Tclose(type);
  H5Dclose(src);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) die("usage: afckf_fuzz_broad_seed IN.hdf5 OUT.hdf5 ROWS chunked|contiguous|latest");
  const std::string layout = argv[4];
  if (layout != "chunked" && layout != "contiguous" && layout != "latest") die("unknown layout " + layout);
  const hsize_t rows = std::strtoull(argv[3], nullptr, 10);
  if (rows == 0) die("ROWS must be a positive whole number");

  const hid_t in = H5Fopen(argv[1], H5F_ACC_RDONLY, H5P_DEFAULT);
  if (in < 0) die(std::string("cannot open ") + argv[1]);
  const hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  if (layout == "latest") H5Pset_libver_bounds(access, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  const hid_t out = H5Fcreate(argv[2], H5F_ACC_TRUNC, H5P_DEFAULT, access);
  if (out < 0) die(std::string("cannot create ") + argv[2]);
  for (const char* name : {"imu_gyr", "imu_acc", "imu_mag", "opt_quat", "movement"})
    copy_rows(in, out, name, rows, layout);

  const hid_t rate_in = H5Aopen(in, "sampling_rate", H5P_DEFAULT);
  if (rate_in < 0) die("no attribute sampling_rate");
  const hid_t rate_type = H5Aget_type(rate_in);
  const hid_t rate_space = H5Aget_space(rate_in);
  std::vector<unsigned char> rate(H5Tget_size(rate_type) *
                                  std::max<hssize_t>(1, H5Sget_simple_extent_npoints(rate_space)));
  H5Aread(rate_in, rate_type, rate.data());
  const hid_t rate_out = H5Acreate2(out, "sampling_rate", rate_type, rate_space, H5P_DEFAULT, H5P_DEFAULT);
  if (rate_out < 0 || H5Awrite(rate_out, rate_type, rate.data()) < 0) die("cannot write sampling_rate");
  H5Aclose(rate_out);
  H5Sclose(rate_space);
  H5Tclose(rate_type);
  H5Aclose(rate_in);
  H5Pclose(access);
  H5Fclose(out);
  H5Fclose(in);
  return 0;
}
