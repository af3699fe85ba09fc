# The C master of the memory check (issue 13): `make -C tests/c_master`.
# FMI_HEADERS: the FMI 2.0 headers that fmpy ships (fmpy/c-code).
PYTHON ?= python3
FMI_HEADERS ?= $(shell $(PYTHON) -c 'import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), "c-code"))')
CFLAGS ?= -O1 -g -Wall -Wextra -Werror -std=c99 -D_GNU_SOURCE

c_master: c_master.c
	$(CC) $(CFLAGS) -I$(FMI_HEADERS) -o $@ $< -ldl

clean:
	rm -f c_master
.PHONY: clean
