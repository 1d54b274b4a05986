/* size_empty.c: size_core.c without the core (the baseline of `flexjoint bench`'s core figures). */
int main(void) { return 0; }
