# Sourced by tools/cross_compare.sh and tests/golden_test.sh: the bytes of an output that are
# hashed. A fit report loses its timings and the names of its inputs; everything else is as written.
canonical() {  # file
    case "$1" in
        *.json) sed -E -e 's/"(seconds|freeze_s|fit_s|attach_s|assemble_s|solve_s)": [0-9.e+-]+/"\1": T/g' \
                       -e 's/^  "(model|control|points|binding)": .*/  "\1": F,/' "$1" ;;
        *) cat "$1" ;;
    esac
}
digest() { canonical "$1" | sha256sum | cut -d' ' -f1; }
