#include "exit_codes.h"

#include <filesystem>
#include <stdexcept>

#include "homeo/data/results_db.h"
#include "homeo/data/storage_error.h"
#include "homeo/spec/spec.h"

namespace homeo::cli {

int ExitCodeFor(const std::exception_ptr& error, bool user_sql) {
  try {
    std::rethrow_exception(error);
  } catch (const engine::BadInput&) {
    return kExitBadInput;
  } catch (const data::QueryError&) {
    return user_sql ? kExitBadInput : kExitError;
  } catch (...) {
    return kExitError;
  }
}

std::string ErrorLine(const std::exception_ptr& error, const std::string& context, bool context_for_other,
                      bool user_sql) {
  const std::string other = context_for_other ? context : "";
  try {
    std::rethrow_exception(error);
  } catch (const engine::BadInput& e) {
    return std::string("error: ") + e.what();
  } catch (const data::QueryError& e) {
    if (!user_sql) return "error: " + (context_for_other ? context : std::string("storage: ")) + e.what();
    return "error: " + context + e.what();
  } catch (const data::StorageError& e) {
    return "error: " + (context_for_other ? context : std::string("storage: ")) + e.what();
  } catch (const std::exception& e) {
    return "error: " + other + e.what();
  } catch (...) {
    return "error: " + other + "unknown error";
  }
}

}  // namespace homeo::cli
