#pragma once
#include <stdexcept>
#include <string>

namespace homeo::data {

/// A failure of the trajectory or results store (HDF5, SQLite, the file system).
class StorageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An SQL statement that cannot be run as given (syntax, unknown table, a write on a read-only
/// connection, more than one statement): the caller's input, not the store, is at fault.
class QueryError : public StorageError {
 public:
  using StorageError::StorageError;
};

}  // namespace homeo::data
