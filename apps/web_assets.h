#pragma once
// The page of `--serve` (apps/web/) and three.js, built into the binary by
// cmake/embed_files.cmake so that the page never reaches the network.

#include <vector>

#include "pivotal/io/web_server.h"

namespace pivotal::app {

/// "/" (index.html), "/pivotal.js", "/pivotal.css" and "/three.min.js".
std::vector<io::WebAsset> webAssets();

}  // namespace pivotal::app
