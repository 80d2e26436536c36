#pragma once
#include <stdexcept>
#include <string>

namespace homeo::data {

/// A failure of the trajectory or results store (HDF5, SQLite, the file system).
class StorageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace homeo::data
