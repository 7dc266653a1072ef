// Feeding image files into a graph: an ImageLoader pass outputs the file named by its `file`
// parameter (a path parameter: relative to the graph file's folder when written in a graph
// file). It loads the file when the graph is built and again when Graph::setParam changes it;
// errors name the pass, the parameter and the file.
#pragma once

namespace guidegraph {

class PassRegistry;

void registerImageLoader(PassRegistry& registry);

}  // namespace guidegraph
