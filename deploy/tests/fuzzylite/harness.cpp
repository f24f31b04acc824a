// Evaluates a .fll or .fis file with the fuzzylite 6 library on rows of
// "goal_bearing neighbour_bearing neighbour_range" from stdin, printing "u1 u2"
// with 17 significant digits.
//
// fuzzylite fires a rule only when its activation degree exceeds its machine
// epsilon (1e-6 by default), which drops rules whose weight is below 1e-6 and
// moves the output by up to ~1e-7; the `fuzzylite` program cannot change that.
// This harness sets it to 1e-12 so the comparison can hold to 1e-9.
#include <fl/Headers.h>

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

int main(int argc, char** argv) {
    if (argc != 3) {
        std::cerr << "usage: harness ENGINE_FILE fll|fis\n";
        return 2;
    }
    fl::fuzzylite::setMachEps(1e-12);
    std::unique_ptr<fl::Engine> engine;
    try {
        const std::string format = argv[2];
        if (format == "fll") {
            engine.reset(fl::FllImporter().fromFile(argv[1]));
        } else {
            engine.reset(fl::FisImporter().fromFile(argv[1]));
        }
    } catch (const std::exception& e) {
        std::cerr << "cannot load " << argv[1] << ": " << e.what() << "\n";
        return 1;
    }
    std::string status;
    if (!engine->isReady(&status)) {
        std::cerr << "engine not ready: " << status << "\n";
        return 1;
    }
    double phi = 0, alpha = 0, range = 0;
    while (std::cin >> phi >> alpha >> range) {
        engine->getInputVariable(0)->setValue(phi);
        engine->getInputVariable(1)->setValue(alpha);
        engine->getInputVariable(2)->setValue(range);
        engine->process();
        std::printf("%.17g %.17g\n", engine->getOutputVariable(0)->getValue(),
                    engine->getOutputVariable(1)->getValue());
    }
    return 0;
}
