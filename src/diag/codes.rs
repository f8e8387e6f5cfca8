//! Every diagnostic code hnnc can emit. Codes are stable: a code is never reused for
//! another meaning. `docs/diagnostics.md` has an example of each, and `tests/ui/` holds
//! one spec per code that must produce it.

macro_rules! codes {
    ($($name:ident = $code:literal, $title:literal;)*) => {
        /// A stable diagnostic code.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $($name,)* }

        impl Code {
            /// Every code, in numeric order.
            pub const ALL: &'static [Code] = &[$(Code::$name,)*];

            /// The code as written in messages, e.g. `E0101`.
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$name => $code,)* }
            }

            /// A short title for the documentation.
            pub fn title(self) -> &'static str {
                match self { $(Code::$name => $title,)* }
            }
        }
    };
}

codes! {
    // Source files and syntax
    InvalidUtf8 = "E0001", "source file is not valid UTF-8";
    FileTooLarge = "E0002", "source file is too large";
    BinaryFile = "E0003", "source file is binary";
    Syntax = "E0004", "syntax error";
    Unclosed = "E0005", "unclosed delimiter";
    Unmatched = "E0006", "unmatched closing delimiter";
    TooDeep = "E0007", "nesting or operator chain too deep";
    NumberRange = "E0008", "number out of range";
    KeywordName = "E0009", "keyword used as a name";
    UnterminatedComment = "E0010", "unterminated block comment";
    // Names and imports
    UnknownName = "E0101", "unknown name";
    DuplicateName = "E0102", "name defined twice";
    WrongKind = "E0103", "name of the wrong kind";
    ImportNotFound = "E0104", "imported file not found";
    ImportCycle = "E0105", "import cycle";
    UnknownFunction = "E0106", "unknown function";
    WrongArgCount = "E0107", "wrong number of arguments";
    UnknownOption = "E0108", "unknown option value";
    // Systems
    MissingDer = "E0201", "state without a derivative";
    DuplicateDer = "E0202", "state with two derivatives";
    DerOfNonState = "E0203", "`der` of something that is not a state";
    NonConstant = "E0204", "value must be a constant";
    BadExponent = "E0205", "exponent is not a whole number";
    ConstCycle = "E0206", "constants defined in terms of each other";
    ConstUndefined = "E0207", "constant is undefined (division by zero, square root of a negative)";
    ConditionalNotAllowed = "E0208", "conditional expression outside a planner";
    ClampBounds = "E0209", "`clamp` bounds out of order";
    UncertaintyOutOfPlace = "E0210", "disturbance or noise used where it cannot act";
    // Units
    UnitMismatch = "E0301", "unit mismatch";
    BadUnit = "E0302", "unit not allowed here";
    // Networks
    NetworkFile = "E0401", "network file missing or unreadable";
    NetworkMalformed = "E0402", "network file malformed";
    NetworkArity = "E0403", "network called with the wrong number of inputs";
    NetworkOutput = "E0404", "network output index out of range or missing";
    NetworkOptions = "E0405", "network options invalid";
    // Planners
    ModeWithoutBlock = "E0501", "mode named by a rule has no `mode` block";
    ModeWithoutRule = "E0502", "`mode` block that no rule selects";
    InputNotAssigned = "E0503", "input not assigned";
    AssignNonInput = "E0504", "assignment to something that is not an input";
    PlannerShape = "E0505", "planner mixes or lacks its parts";
    MissingPeriod = "E0506", "planner has no control period";
    BadTrigger = "E0507", "trigger invalid";
    RuleOrder = "E0508", "rules out of order";
    ArgmaxCount = "E0509", "argmax modes do not match the network outputs";
    DuplicateAssign = "E0510", "input assigned twice";
    // Sets and scenarios
    NonLinearSet = "E0601", "set constraint is not linear in the states";
    SetNotOverStates = "E0602", "set constraint uses something that is not a state";
    BadInterval = "E0603", "interval empty or not finite";
    InitialIncomplete = "E0604", "initial set does not cover every state";
    InitialDuplicate = "E0605", "state given twice in the initial set";
    NotAClock = "E0606", "update variable is not a clock";
    UpdateOffStep = "E0607", "update time is not on a control step";
    BadTime = "E0608", "time not positive or not on a control step";
    MissingHorizon = "E0609", "scenario has no horizon";
    BadSetShape = "E0610", "comparison cannot form a set";
    TooManySteps = "E0611", "horizon has too many control steps";
    WindowOutside = "E0612", "`during` window outside the analysed time";
    // Verify and train
    SystemMismatch = "E0701", "planner and scenario are for different systems";
    ExpectWindow = "E0702", "window expectation without a window";
    BadOption = "E0703", "option value invalid";
    DuplicateOption = "E0704", "option given twice";
    TrainMismatch = "E0705", "expert and target do not fit";
    NetworkMethodTwice = "E0706", "network given a method twice";
    DuplicateVerifyName = "E0707", "verify block name defined twice";
    // Warnings
    UnusedUpdateTrigger = "W0001", "`trigger on update` in a scenario without updates";
    UnusedItem = "W0002", "item declared but never used";
    MethodForUncalled = "W0003", "method given for a network the planner does not call";
    UnnamedDuplicate = "W0004", "unnamed verify blocks of the same planner and scenario";
}
