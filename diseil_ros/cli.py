"""placeholder"""
def main() -> None:
    print("diseil")
