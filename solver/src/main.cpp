#include <cstdio>
int main(int argc, char** argv) { std::printf("fosc-solver placeholder\n"); return 0; }
