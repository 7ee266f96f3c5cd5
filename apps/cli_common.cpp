#include "cli_common.h"

#include <iostream>
#include <stdexcept>

#include "pivotal/io/error.h"

namespace pivotal::app {

int guarded(const std::string& command, const std::function<int()>& body) {
  try {
    return body();
  } catch (const io::InputError& e) {
    std::cerr << "pivotal " << command << ": error: " << e.what() << "\n";
  } catch (const std::invalid_argument& e) {
    std::cerr << "pivotal " << command << ": error: " << e.what() << "\n";
  } catch (const std::bad_alloc&) {
    std::cerr << "pivotal " << command << ": error: out of memory\n";
  } catch (const std::exception& e) {
    std::cerr << "pivotal " << command << ": error: " << e.what() << "\n";
  }
  return kExitBadInput;
}

}  // namespace pivotal::app
