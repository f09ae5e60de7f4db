cmake_minimum_required(VERSION 3.18)
project(fosc_solver LANGUAGES CXX)
add_subdirectory(solver)
