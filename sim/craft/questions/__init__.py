"""CRAFT's questions in our own code: the functional modules, the generator, CRAFT's filters, the prompt."""

from sim.craft.questions.answers import AnswerResult, agreement, answer_all, answer_one
from sim.craft.questions.dataset import evaluation_set, summary, task_id, video_questions
from sim.craft.questions.engine import INVALID, ProgramError, answer_str, execute, run_program
from sim.craft.questions.filters import balance, perturb_spec, post_process, sieve
from sim.craft.questions.generate import generate_for_record, instantiate_program, question_text
from sim.craft.questions.prompt import QuestionTextError, prompt_text
from sim.craft.questions.record import Event, Record, RecordError, SceneObject
from sim.craft.questions.reference import (
    CATEGORIES,
    REFERENCE_VARIABLE,
    CraftReferenceMissingError,
    QuestionFiles,
    question_files,
    read_jsonl,
    reference_dir,
)
from sim.craft.questions.tasks import CraftQuestion, CraftTasks, UnknownQuestionError

__all__ = [
    "AnswerResult",
    "CATEGORIES",
    "CraftQuestion",
    "CraftReferenceMissingError",
    "CraftTasks",
    "Event",
    "INVALID",
    "ProgramError",
    "QuestionFiles",
    "QuestionTextError",
    "REFERENCE_VARIABLE",
    "Record",
    "RecordError",
    "SceneObject",
    "UnknownQuestionError",
    "agreement",
    "answer_all",
    "answer_one",
    "answer_str",
    "balance",
    "evaluation_set",
    "execute",
    "generate_for_record",
    "instantiate_program",
    "perturb_spec",
    "post_process",
    "prompt_text",
    "question_files",
    "question_text",
    "read_jsonl",
    "reference_dir",
    "run_program",
    "sieve",
    "summary",
    "task_id",
    "video_questions",
]
