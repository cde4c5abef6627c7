#include <algorithm>
#include <cctype>
#include <filesystem>

#include "afckf/core/inputs.hpp"
#include "afckf/io/trial.hpp"

namespace afckf {

Trial read_trial(const std::string& path) {
  note_input(path);  // no output of this run may replace it
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".csv") return read_csv_trial(path);
  if (ext == ".hdf5" || ext == ".h5") return read_broad_hdf5(path);
  throw InputError(path + ": unknown file type '" + ext + "' (expected .csv, .hdf5 or .h5)");
}

}  // namespace afckf
