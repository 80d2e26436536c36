#include "command_line.h"

#include <cctype>
#include <cstdlib>
#include <exception>
#include <iostream>

#include "exit_codes.h"

namespace po = boost::program_options;

namespace homeo::cli {

int Usage(const std::string& error) {
  std::cerr << "error: " << error << "\n(see 'homeo --help')\n";
  return kExitBadInput;
}

bool Parse(const std::vector<std::string>& args, po::options_description& desc, po::positional_options_description& pos,
           po::variables_map& vm, const char* usage, int& code) {
  desc.add_options()("help,h", "show this help");
  try {
    // No abbreviations: "--ma" is an error, not a guess (pareto reads --max/--min in order).
    const int style = po::command_line_style::default_style & ~po::command_line_style::allow_guessing;
    po::store(po::command_line_parser(args).options(desc).positional(pos).style(style).run(), vm);
    if (vm.count("help")) {
      std::cout << "usage: " << usage << "\n\n" << desc << "\n";
      code = kExitOk;
      return false;
    }
    po::notify(vm);
  } catch (const po::required_option& e) {
    std::string name = e.get_option_name();
    while (!name.empty() && name[0] == '-') name.erase(0, 1);
    for (auto& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    std::cerr << "error: missing argument " << name << "\nusage: " << usage << " (see --help)\n";
    code = kExitBadInput;
    return false;
  } catch (const po::error& e) {
    std::cerr << "error: " << e.what() << "\nusage: " << usage << " (see --help)\n";
    code = kExitBadInput;
    return false;
  }
  return true;
}

int Finish(int code) {
  if (code == kExitError) {
    std::cout.flush();
    std::cerr.flush();
    std::_Exit(code);
  }
  return code;
}

int Fail(const std::string& context, bool context_for_other, bool user_sql) {
  const std::exception_ptr e = std::current_exception();
  std::cerr << ErrorLine(e, context, context_for_other, user_sql) << "\n";
  return Finish(ExitCodeFor(e, user_sql));
}

}  // namespace homeo::cli
