// Finding the data files magrec ships (e.g. the IGRF coefficient table) at run time.
//
// data_file("igrf14coeffs.txt") returns the path of the first existing regular file among:
//   1. $MAGREC_DATA_DIR/<name>                      (environment override)
//   2. <directory of the running executable>/../share/magrec/<name>   (installed CLI, relocatable)
//   3. <install prefix>/share/magrec/<name>         (compile-time MAGREC_INSTALL_DATA_DIR: the
//                                                    CMAKE_INSTALL_PREFIX the library was built for)
//   4. <source tree>/data/<name>                    (compile-time MAGREC_SOURCE_DATA_DIR)
// and throws InputError listing every place tried when none exists. A program linked against an
// installed magrec thus finds the data by itself (3); after moving the installed tree elsewhere,
// set MAGREC_DATA_DIR=<new prefix>/share/magrec.
#pragma once

#include <string>

namespace magrec {

std::string data_file(const std::string& name);

}  // namespace magrec
