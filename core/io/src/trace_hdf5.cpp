// The HDF5 trace writer (afckf/io/trace.hpp), on libhdf5's C API.
#include <hdf5.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>

#include "afckf/core/error.hpp"
#include "afckf/io/trace.hpp"

namespace afckf {

namespace {

/// An HDF5 identifier closed by `close` when it goes out of scope.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

[[noreturn]] void fail(const TraceLabels& labels, const std::string& what) {
  throw Error("HDF5 trace of " + labels.trial + ", " + labels.filter + ": " + what);
}

void check(herr_t status, const TraceLabels& labels, const std::string& what) {
  if (status < 0) fail(labels, what + " failed");
}

/// A string attribute (fixed length, ASCII/UTF-8 as given) on `where`.
void put_string(hid_t where, const char* name, const std::string& value, const TraceLabels& labels) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  if (!type.ok()) fail(labels, "string type");
  check(H5Tset_size(type.get(), value.empty() ? 1 : value.size()), labels, "string size");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), labels, "string encoding");
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(where, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok()) fail(labels, std::string("attribute ") + name);
  const std::string data = value.empty() ? std::string(1, '\0') : value;
  check(H5Awrite(attr.get(), type.get(), data.data()), labels, std::string("attribute ") + name);
}

/// The column names as one fixed-length string array attribute "columns".
void put_columns(hid_t where, const std::vector<std::string>& names, const TraceLabels& labels) {
  std::size_t width = 1;
  for (const auto& n : names) width = std::max(width, n.size());
  std::string packed(width * names.size(), '\0');
  for (std::size_t i = 0; i < names.size(); ++i) packed.replace(i * width, names[i].size(), names[i]);
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  check(H5Tset_size(type.get(), width), labels, "string size");
  check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), labels, "string padding");
  const hsize_t count = names.size();
  Handle space(H5Screate_simple(1, &count, nullptr), H5Sclose);
  Handle attr(H5Acreate2(where, "columns", type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok()) fail(labels, "attribute columns");
  check(H5Awrite(attr.get(), type.get(), packed.data()), labels, "attribute columns");
}

std::mutex& hdf5_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

void require_csv_trace(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  bool hdf5 = ext == ".h5" || ext == ".hdf5";
  std::error_code ec;
  if (!hdf5 && std::filesystem::is_regular_file(path, ec)) {  // never open a FIFO to look
    // HDF5's signature at offset 0 (a file with a user block has it later; afckf writes none).
    std::ifstream in(path, std::ios::binary);
    char head[8] = {};
    hdf5 = in.read(head, sizeof head) && std::memcmp(head, "\x89HDF\r\n\x1a\n", 8) == 0;
  }
  if (hdf5) throw InputError(path + ": afckf plot reads CSV traces; write them with --trace-format csv");
}

std::string format_trace_hdf5(const Trial& trial, const std::vector<Quat>& estimates, const DiagnosticTrace& trace,
                              const TraceLabels& labels) {
  const TraceTable table = trace_table(trial, estimates, trace);
  for (const auto& name : table.names)
    if (name.empty() || name == "." || name.find('/') != std::string::npos)
      fail(labels, "column '" + name + "' cannot name a dataset");
  const std::size_t columns = table.names.size(), rows = table.rows();

  std::lock_guard<std::mutex> lock(hdf5_mutex());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // failures are our exceptions, not libhdf5's prints
  // The core driver without a backing store: the file is made in memory and never touches
  // the disk here; the caller writes its image through the checked writers.
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  check(H5Pset_fapl_core(fapl.get(), std::size_t{1} << 20, 0), labels, "in-memory file");
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  // No time stamps on any object: the same trace gives the same bytes.
  check(H5Pset_obj_track_times(fcpl.get(), 0), labels, "time stamps off");
  Handle file(H5Fcreate("afckf-trace.h5", H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose);
  if (!file.ok()) fail(labels, "file creation failed");

  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  check(H5Pset_obj_track_times(dcpl.get(), 0), labels, "time stamps off");
  const hsize_t n = rows;
  if (rows > 0) {
    const hsize_t chunk = std::min<hsize_t>(n, 65536);
    check(H5Pset_chunk(dcpl.get(), 1, &chunk), labels, "chunking");
    if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) {
      check(H5Pset_shuffle(dcpl.get()), labels, "shuffle filter");
      check(H5Pset_deflate(dcpl.get(), 6), labels, "deflate filter");
    }
  }
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  std::vector<float> column(rows);
  for (std::size_t c = 0; c < columns; ++c) {
    for (std::size_t i = 0; i < rows; ++i) column[i] = static_cast<float>(table.values[i * columns + c]);
    Handle ds(H5Dcreate2(file.get(), table.names[c].c_str(), H5T_IEEE_F32LE, space.get(), H5P_DEFAULT, dcpl.get(),
                         H5P_DEFAULT),
              H5Dclose);
    if (!ds.ok()) fail(labels, "dataset '" + table.names[c] + "' (a column named twice?)");
    if (rows > 0)
      check(H5Dwrite(ds.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, column.data()), labels,
            "writing '" + table.names[c] + "'");
  }
  put_columns(file.get(), table.names, labels);
  put_string(file.get(), "filter", labels.filter, labels);
  put_string(file.get(), "trial", labels.trial, labels);
  put_string(file.get(), "format", "afckf-trace", labels);
  put_string(file.get(), "afckf_version", labels.afckf_version, labels);
  {
    Handle scalar(H5Screate(H5S_SCALAR), H5Sclose);
    Handle attr(H5Acreate2(file.get(), "format_version", H5T_STD_I32LE, scalar.get(), H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose);
    const int version = kTraceHdf5Version;
    if (!attr.ok() || H5Awrite(attr.get(), H5T_NATIVE_INT, &version) < 0) fail(labels, "attribute format_version");
  }
  check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), labels, "flush");
  const ssize_t size = H5Fget_file_image(file.get(), nullptr, 0);
  if (size <= 0) fail(labels, "file image size");
  std::string image(static_cast<std::size_t>(size), '\0');
  if (H5Fget_file_image(file.get(), image.data(), image.size()) != size) fail(labels, "file image");
  return image;
}

}  // namespace afckf
