/* A left-wall follower for mms, in C, for the tests: MOVES moves, then it exits. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int ask(const char *command, const char *expect) {
    char line[64];
    printf("%s\n", command);
    fflush(stdout);
    if (!fgets(line, sizeof line, stdin)) exit(1);
    line[strcspn(line, "\r\n")] = 0;
    return strcmp(line, expect) == 0;
}

int main(int argc, char **argv) {
    int moves = argc > 1 ? atoi(argv[1]) : 40;
    for (int i = 0; i < moves; i++) {
        if (ask("wallLeft", "false")) ask("turnLeft", "ack");
        while (ask("wallFront", "true")) ask("turnRight", "ack");
        if (!ask("moveForward", "ack")) fprintf(stderr, "crashed\n");
    }
    return 0;
}
