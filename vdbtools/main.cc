// Placeholder dispatcher; replaced by the real CLI table.
#include <cstdio>
int main() { std::fputs("metamer: under construction\n", stderr); return 1; }
