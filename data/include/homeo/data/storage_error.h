#pragma once
#include <stdexcept>
#include <string>

namespace homeo::data {

/// A failure of the trajectory or results store (HDF5, SQLite, the file system). An HDF5 failure
/// reads "HDF5: <what> failed", then the system error a user can act on, if any ("(No space
/// left on device)"), then HDF5's own error stack "(HDF5: function: description [major: minor];
/// ...)", from the API call down to where HDF5 detected the error.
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
