#include <stdio.h>
#include "atdrive/version.h"
int main(void) { printf("atdrive %s\n", atd_version()); return 0; }
