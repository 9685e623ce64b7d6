# Per-target build settings shared by every Drape target.
#
# drape_target_defaults(target): warnings (PRIVATE), optional -Werror, sanitizers and the
# floating-point contract. Floating-point contraction (a*b+c fused into one rounding) is turned
# off so that a scene gives bit-identical states in Debug and Release, with and without
# -march=native: the golden-hash determinism test depends on it. sqrt need not set errno,
# which lets the force kernel vectorise (results are unchanged: sqrt is exactly rounded).
function(drape_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion -ffp-contract=off -fno-math-errno)
  if(DRAPE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(DRAPE_NATIVE)
    # GCC 12 reports false "may be used uninitialized" warnings inside its AVX-512 intrinsics
    # when inlining Eigen's vectorised code.
    target_compile_options(${target} PRIVATE -march=native -Wno-maybe-uninitialized)
  endif()
  if(DRAPE_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()
