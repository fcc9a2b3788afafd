from baroinv.cli import console

console()
